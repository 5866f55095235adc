"""The paper's Algorithm 1: contact detector, sweeper, contact sets, contact model.

May import :mod:`explorer.map`; never runtime, strategies or anything above them.
"""

from typing import TYPE_CHECKING

from planners.plugins import lazy_exports

if TYPE_CHECKING:
    from explorer.sweeping.contact_model import FrictionCone, TorqueReading
    from explorer.sweeping.contact_sets import ContactSet, SetStatus
    from explorer.sweeping.detector import ContactDetector, DetectorOptions, deflection_magnitude
    from explorer.sweeping.options import SweeperOptions
    from explorer.sweeping.sweeper import Sweeper, UpdateResult

__all__ = [
    "ContactDetector",
    "ContactSet",
    "DetectorOptions",
    "FrictionCone",
    "SetStatus",
    "Sweeper",
    "SweeperOptions",
    "TorqueReading",
    "UpdateResult",
    "deflection_magnitude",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "ContactDetector": "explorer.sweeping.detector:ContactDetector",
    "ContactSet": "explorer.sweeping.contact_sets:ContactSet",
    "DetectorOptions": "explorer.sweeping.detector:DetectorOptions",
    "FrictionCone": "explorer.sweeping.contact_model:FrictionCone",
    "SetStatus": "explorer.sweeping.contact_sets:SetStatus",
    "Sweeper": "explorer.sweeping.sweeper:Sweeper",
    "SweeperOptions": "explorer.sweeping.options:SweeperOptions",
    "TorqueReading": "explorer.sweeping.contact_model:TorqueReading",
    "UpdateResult": "explorer.sweeping.sweeper:UpdateResult",
    "deflection_magnitude": "explorer.sweeping.detector:deflection_magnitude",
})
