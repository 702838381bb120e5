"""Where the swing foot could land and still bring the DCM back to its plan: the capture region
of Eq. 6-7 (`capture_region`), and whether it meets the reachable region."""

from dcm_stepping.controllers.capture.capture_region import (
    CaptureRegion,
    capture_region,
    polygon_gap_m,
)

__all__ = ["CaptureRegion", "capture_region", "polygon_gap_m"]
