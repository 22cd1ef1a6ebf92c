"""ARMAX prediction-error identification with frequency-dependent uncertainty.

Depends on numpy, scipy and control only; never imports the other satid packages.
Plain arrays in, small result objects out:

- data: :class:`Experiment` (one record), lists of them (multi-experiment data), CSV/NPZ files;
- estimation: :func:`fit_armax`, :func:`fit_arx`, :func:`fit_oe`, :func:`fit_bj` ->
  :class:`ArmaxModel` ... (frequency response and disturbance
  spectrum with first-order uncertainty, poles, zeros, stability, modes, prediction,
  simulation, JSON); every structure's model is a :class:`PolynomialModel` and
  :func:`load_model` reads any saved one; :func:`fit_greybox` fits the named physical
  parameters of a continuous-time model (:class:`GreyboxModel`);
- checks: :func:`etfe`, :func:`residual_tests`, :func:`select_order`, :func:`reduce`;
  the validation gate :func:`validate` (:class:`Validation`) and the structure search
  :func:`search_structure` (:class:`StructureChoice`);
  :func:`classify_modes` puts every identified mode in one class (physical, out of band,
  cancelling, non-minimum phase, spurious; :func:`physical_modes` for control design);
- experiments: :mod:`identification.excitation` signals within actuator limits,
  :mod:`identification.weighting` of the uncertainty over the band of interest,
  least-costly experiments from the information matrix (:func:`design_experiment`,
  realised by :func:`stepped_dwell`; :func:`experiment_time_bound` for any input);
- the automated campaign: :func:`run_campaign` with :class:`CampaignSettings`;
- certification for control: :class:`Certification`, the :data:`Certifier` seam to ``acs``.
"""

from identification.armax import fit_armax
from identification.arx import fit_arx
from identification.campaign_design import design_excitation
from identification.certification import ROBUST_K, Certification, Certifier, robust_index_curve
from identification.data import Experiment, as_experiments
from identification.dataio import read_csv, read_npz, write_csv, write_npz
from identification.etfe import EtfeResult, etfe
from identification.excitation import (
    ActuatorLimits,
    Excitation,
    SpeedLimits,
    amplitude_limit,
    dwell_chirp,
    log_chirp,
    white_noise,
)
from identification.greybox import GreyboxModel, SampledSensor, fit_greybox
from identification.input_design import ExperimentDesign, design_experiment
from identification.loop import Experimenter, State, run_campaign
from identification.model import (
    ArmaxModel,
    ArxModel,
    BjModel,
    ModeEstimate,
    OeModel,
    PolynomialModel,
    RealPole,
    load_model,
)
from identification.modes import ClassifiedMode, classify_modes, mode_warnings, physical_modes
from identification.order import OrderSelection, select_order
from identification.output_error import fit_bj, fit_oe
from identification.records import CampaignResult, IterationRecord
from identification.reduction import ReducedModel, reduce
from identification.residuals import ResidualTests, residual_tests
from identification.search import Candidate, StructureChoice, search_structure
from identification.settings import CampaignSettings, SettingError
from identification.stepped import stepped_dwell
from identification.time_bound import experiment_time_bound
from identification.validity import Check, Validation, validate
from identification.weighting import band_weighting, uncertain_bands, weighted_uncertainty_db

__all__ = [
    "ROBUST_K",
    "ActuatorLimits",
    "ArmaxModel",
    "ArxModel",
    "BjModel",
    "CampaignResult",
    "CampaignSettings",
    "Candidate",
    "Certification",
    "Certifier",
    "Check",
    "ClassifiedMode",
    "EtfeResult",
    "Excitation",
    "Experiment",
    "ExperimentDesign",
    "Experimenter",
    "GreyboxModel",
    "IterationRecord",
    "ModeEstimate",
    "OeModel",
    "OrderSelection",
    "PolynomialModel",
    "RealPole",
    "ReducedModel",
    "ResidualTests",
    "SampledSensor",
    "SettingError",
    "SpeedLimits",
    "State",
    "StructureChoice",
    "Validation",
    "amplitude_limit",
    "as_experiments",
    "band_weighting",
    "classify_modes",
    "design_excitation",
    "design_experiment",
    "dwell_chirp",
    "etfe",
    "experiment_time_bound",
    "fit_armax",
    "fit_arx",
    "fit_bj",
    "fit_greybox",
    "fit_oe",
    "load_model",
    "log_chirp",
    "mode_warnings",
    "physical_modes",
    "read_csv",
    "read_npz",
    "reduce",
    "residual_tests",
    "robust_index_curve",
    "run_campaign",
    "search_structure",
    "select_order",
    "stepped_dwell",
    "uncertain_bands",
    "validate",
    "weighted_uncertainty_db",
    "white_noise",
    "write_csv",
    "write_npz",
]
