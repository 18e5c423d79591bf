"""Change detection for SEAPoT: has the target world stopped looking like the source?

Paper section 3.1: the agent watches each state's sensor readings over time and looks for
changepoints. `BOCPD` is an online Bayesian changepoint detector (Adams and MacKay) for one
stream; `DetectorBank` runs one per state in shared arrays, primed from the source task's
readings; `ProductPartition` is the exact offline analysis of a whole series (Barry and
Hartigan's product partitions, Fearnhead's recursions). The agent's other signal, a
transition its target model did not expect, is the model's own verdict
(`seapot.target_model.Verdict`); `seapot.change` joins the two.

Defaults suit voxelhome's distance sensor; docs/changepoint.md explains the change
probability reported and every default, with its units.
"""

from seapot.changepoint.bank import BankReadings, DetectorBank
from seapot.changepoint.bocpd import BOCPD, ChangeReading
from seapot.changepoint.defaults import (
    DEFAULT_HAZARD_RATE,
    DISTANCE_NOISE_SIGMA,
    DISTANCE_SENSOR_RANGE,
    DetectorSettings,
    distance_sensor_prior,
    settings_for_sensor,
)
from seapot.changepoint.hazard import ConstantHazard, Hazard
from seapot.changepoint.metrics import hausdorff, precision_recall
from seapot.changepoint.offline import ProductPartition
from seapot.changepoint.prior import NormalGammaPrior

__all__ = [
    "BOCPD",
    "DEFAULT_HAZARD_RATE",
    "DISTANCE_NOISE_SIGMA",
    "DISTANCE_SENSOR_RANGE",
    "BankReadings",
    "ChangeReading",
    "ConstantHazard",
    "DetectorBank",
    "DetectorSettings",
    "Hazard",
    "NormalGammaPrior",
    "ProductPartition",
    "distance_sensor_prior",
    "hausdorff",
    "precision_recall",
    "settings_for_sensor",
]
