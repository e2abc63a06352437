"""drillstring: coupled axial, lateral and torsional drillstring vibrations with active control."""

__all__ = []
