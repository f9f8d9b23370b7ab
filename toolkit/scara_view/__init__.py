"""scara-view: replay SCARA-arm sessions through marker detectors and trackers, in Rerun."""

__version__ = "0.1.0"
