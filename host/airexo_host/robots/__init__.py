"""Robot description data: generated URDF/SRDF per arm model and scene files (see generate.py)."""
