"""A real Quanser rig through the HIL Python API, safe by construction (see docs/hardware.md)."""
