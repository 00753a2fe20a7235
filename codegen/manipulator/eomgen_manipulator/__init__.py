"""Model-file generator for flexible manipulators (flexible-manipulator paper, section 4).

A member is cut into rigid segments joined by passive elastic joints (4.3), (4.5); the active
joint of each member carries viscous and Coulomb friction (4.6). See docs/flexible-manipulators.md.
"""

__all__ = ["section", "segment", "stiffness", "spec", "writer", "modes"]
