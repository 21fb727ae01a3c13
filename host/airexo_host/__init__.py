"""AirExo host library: transports -> protocol -> stream -> calib -> robot -> teleop/record/view."""

__version__ = "0.1.0"
