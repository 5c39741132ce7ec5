"""The reproduction report (``flowdivider reproduce``) and the rig calibration."""

from flowdivider.report.reproduce import ReproduceConfig, ReproduceResult, reproduce

__all__ = ["ReproduceConfig", "ReproduceResult", "reproduce"]
