"""GyroStream, the gyro stepped by superposition, against the gyro itself on the same record."""

from __future__ import annotations

import numpy as np
import pytest

from gyro import Gyro, GyroConfig, kernels
from gyro.stream import GyroStream

ERRORS = {"scale_factor_error": (300.0, -200.0, 100.0),
          "misalignment": (1e-3, -2e-3, 5e-4, 0.0, 1e-3, -1e-3), "bias": (0.05, 0.0, -0.1)}


def _record(n: int, dt: float) -> np.ndarray:
    t = np.arange(n) * dt
    return np.column_stack([0.02 * np.sin(2 * np.pi * 1.3 * t), 0.01 * np.cos(2 * np.pi * 0.2 * t),
                            0.005 * np.sign(np.sin(2 * np.pi * 0.7 * t))])


@pytest.mark.parametrize("config", [
    GyroConfig(quantize=False, **ERRORS),
    GyroConfig(filter="kaiser", filter_taps=64, kaiser_cutoff=25, quantize=False, **ERRORS),
    GyroConfig(output_rate=40, quantize=False),
])
def test_stream_equals_the_gyro_to_rounding_unquantized(config):
    dt_out = 1.0 / config.output_rate
    dt_in = dt_out / 2
    outputs = 800
    rate = _record(outputs * 2 + 1, dt_in)
    expected = Gyro(config, np.random.default_rng([3, 1])).measure(rate, dt_in).delta_angle
    stream = GyroStream(config, np.random.default_rng([3, 1]), dt_in, outputs)
    pieces = [stream.measure(rate[:3])] + [stream.measure(rate[i:i + 2])
                                           for i in range(3, len(rate), 2)]
    got = np.concatenate(pieces)
    assert got.shape == expected.shape
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-14 * np.max(np.abs(expected)))
    rows = GyroStream(config, np.random.default_rng([3, 1]), dt_in, outputs)  # a loop's lists
    stepped = [rows.step(rate[:3].tolist())] + [rows.step(rate[i:i + 2].tolist())
                                                for i in range(3, len(rate), 2)]
    assert np.array_equal(np.array(stepped).reshape(-1, 3), got)


@pytest.mark.parametrize("config", [
    GyroConfig(quantize=False, **ERRORS),
    GyroConfig(filter="kaiser", filter_taps=64, kaiser_cutoff=25, quantize=False),
    GyroConfig(output_rate=40, quantize=False, rate_random_walk=0.5),
])
def test_still_record_noise_is_the_same_bits_at_every_input_rate(config):
    """GyroStream and the flight's true bias take the noise from one still sample per output."""
    dt_out = 1.0 / config.output_rate
    records = [Gyro(config, np.random.default_rng([5, 2])).measure(
        np.zeros((300 * k + 1, 3)), dt_out / k).delta_angle for k in (1, 2, 5, 40)]
    assert np.std(records[0]) > 0
    for record in records[1:]:
        assert np.array_equal(record, records[0])


def test_quantized_stream_agrees_with_the_gyro_to_the_lsb():
    """Same quantizer, inputs equal to ~1e-16: outputs equal but for rare one-LSB flips."""
    config = GyroConfig(**ERRORS)
    dt_in, outputs = 0.025, 4000
    rate = _record(outputs * 2 + 1, dt_in)
    expected = Gyro(config, np.random.default_rng(7)).measure(rate, dt_in).delta_angle
    stream = GyroStream(config, np.random.default_rng(7), dt_in, outputs)
    got = np.concatenate([stream.measure(rate[:1])] + [stream.measure(rate[i:i + 2])
                                                       for i in range(1, len(rate), 2)])
    lsb = config.resolved().rate_lsb * np.pi / 180 / 2000
    assert np.max(np.abs(got - expected)) <= 1.0001 * lsb
    assert np.mean(got == expected) > 0.999


def test_stream_refuses_what_it_cannot_do():
    stream = GyroStream(GyroConfig(), np.random.default_rng(0), 0.025, 2)
    with pytest.raises(ValueError, match="built for 2 outputs"):
        stream.measure(np.zeros((6, 3)))
    with pytest.raises(ValueError, match="rate must be finite and stay below"):
        GyroStream(GyroConfig(), np.random.default_rng(0), 0.025, 2).measure(np.full((1, 3), 8.0))
    for bad in ([[0.0, 0.0]], [[0.0, 0.0, float("nan")]], [[0.0, 0.0, 9]], [0.0, 0.0, 0.0]):
        with pytest.raises(ValueError, match="rate must be"):
            GyroStream(GyroConfig(), np.random.default_rng(0), 0.025, 2).step(bad)
    with pytest.raises(ValueError, match="dt_in must divide"):
        GyroStream(GyroConfig(), np.random.default_rng(0), 0.03, 2)


compiled_only = pytest.mark.skipif(not kernels.COMPILED,
                                   reason="gyro/_stream.c not built or SATID_PURE_PYTHON=1")


def test_the_compiled_output_is_built_unless_the_python_form_is_asked_for():
    """CI builds the extension: a failed build must not pass silently as the slower form."""
    assert kernels.COMPILED != kernels.PURE_PYTHON


@compiled_only
def test_compiled_output_agrees_with_the_numpy_form_to_the_lsb():
    """gyro/_stream.c against gyro.stream_output on 600 outputs of three gyros: unquantized
    equal to 1e-14 of the largest output (the sums are associated differently), quantized
    within one LSB with at least 99.5 % of the outputs equal; the same bits when rerun."""
    from gyro import _stream, stream_output
    rng = np.random.default_rng(9)
    weights = rng.uniform(0.0, 0.01, 7).tolist()
    errors = (np.eye(3) + rng.normal(scale=1e-3, size=(3, 3))).ravel().tolist()
    noise = rng.normal(scale=1e-6, size=(600, 3)).tolist()
    recent = _record(600 + 7, 0.025).tolist()
    lsb = 1e-7
    for quantize in (False, True):
        forms = [stream_output.DeltaAngleOutput(weights, errors, noise, lsb, quantize),
                 kernels.DeltaAngleOutput(weights, errors, noise, lsb, quantize),
                 kernels.DeltaAngleOutput(weights, errors, noise, lsb, quantize)]
        assert isinstance(forms[1], _stream.DeltaAngleOutput)
        got = np.array([[form.output(recent, m + 7, m) for m in range(600)] for form in forms])
        assert np.array_equal(got[1], got[2])
        if quantize:
            assert np.max(np.abs(got[1] - got[0])) <= 1.0001 * lsb
            assert np.mean(got[1] == got[0]) >= 0.995
        else:
            np.testing.assert_allclose(got[1], got[0], rtol=0,
                                       atol=1e-14 * np.max(np.abs(got[0])))


def test_bias_record_is_the_true_bias_of_the_same_seed():
    """The stream's slow error part is, to the bit, what the flight's true bias recomputes."""
    from runs.experimenters.closed_loop import true_bias
    config = GyroConfig(bias=(0.1, -0.2, 0.05), rate_random_walk=0.5)
    stream = GyroStream(config, np.random.default_rng([4, 1, 2]), 0.025, 500)
    expected = true_bias(config, [4, 1, 2], 500)
    assert np.std(expected[:, 0]) > 0
    assert np.array_equal(stream.bias_record, expected)


@compiled_only
def test_compiled_output_survives_arguments_that_change_under_it():
    """Hostile rows (a float that empties the list as it converts) give an exception or the
    snapshot's value, never a crash (the compiled step works on a snapshot)."""
    recent = [[0.0, 0.0, 0.0]] * 7

    class Emptying:
        def __float__(self):
            recent.clear()
            return 0.0
    rows = list(recent)
    rows[0] = [Emptying(), 0.0, 0.0]
    recent[:] = rows
    step = kernels.DeltaAngleOutput([0.1] * 7, None, [[0.0] * 3], 1.0, False)
    assert step.output(recent, 7, 0)[0] == 0.0
    with pytest.raises(IndexError, match="out of range"):
        step.output([[0.0] * 3] * 7, 7, 1)
    with pytest.raises(ValueError, match="67108864 LSB"):
        kernels.DeltaAngleOutput([1.0], None, [[0.0] * 3], 1.0, True).output([[1e9] * 3], 1, 0)
