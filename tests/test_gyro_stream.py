"""GyroStream, the gyro stepped by superposition, against the gyro itself on the same record."""

from __future__ import annotations

import numpy as np
import pytest

from gyro import Gyro, GyroConfig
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


def test_compiled_output_is_built_and_gives_the_python_forms_bits(monkeypatch):
    """gyro/_stream.c (pip built it) against the Python _output and quantizer, to the bit."""
    import gyro.stream as streamed
    assert streamed._compiled is not None, "gyro/_stream.c was not built"
    for config in (GyroConfig(**ERRORS), GyroConfig(quantize=False, **ERRORS), GyroConfig()):
        rate = _record(2 * 600 + 1, 0.025).tolist()
        outputs = []
        for compiled in (streamed._compiled, None):
            monkeypatch.setattr(streamed, "_compiled", compiled)
            stream = GyroStream(config, np.random.default_rng(9), 0.025, 600)
            outputs.append([stream.step(rate[:3])] + [stream.step(rate[i:i + 2])
                                                      for i in range(3, len(rate), 2)])
        assert outputs[0] == outputs[1]


def test_bias_record_is_the_true_bias_of_the_same_seed():
    """The stream's slow error part is, to the bit, what the flight's true bias recomputes."""
    from runs.experimenters.closed_loop import true_bias
    config = GyroConfig(bias=(0.1, -0.2, 0.05), rate_random_walk=0.5)
    stream = GyroStream(config, np.random.default_rng([4, 1, 2]), 0.025, 500)
    expected = true_bias(config, [4, 1, 2], 500)
    assert np.std(expected[:, 0]) > 0
    assert np.array_equal(stream.bias_record, expected)


def test_compiled_output_survives_arguments_that_change_under_it():
    """Hostile rows and residuals (a float or int that empties the lists as it converts) give
    an exception, never a crash (the compiled step works on snapshots)."""
    import gyro.stream as streamed
    recent = [[0.0, 0.0, 0.0]] * 7

    class Emptying:
        def __float__(self):
            recent.clear()
            return 0.0
    rows = list(recent)
    rows[0] = [Emptying(), 0.0, 0.0]
    recent[:] = rows
    assert streamed._compiled.output([0.1] * 7, recent, 7, None, [0.0] * 3, 1.0, None)[0] == 0.0
    with pytest.raises(TypeError, match="residual must be a list of 3 ints"):
        streamed._compiled.output([0.1] * 7, [[0.0] * 3] * 7, 7, None, [0.0] * 3, 1.0,
                                  [0, 0.5, 0])
