"""AirExo parametric CAD: joint module, limiter, linkages sized from a robot, gripper, base, BOM, guide.

Entry point: `airexo-host cad` (host/airexo_host/cad_cmd.py) -> generate.generate(robot, scale, out).
"""
