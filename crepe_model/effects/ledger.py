"""Indices of the energy ledger: work and dissipation integrated every step in the loop."""

WORK_SUBSTRATE = 0  # work of the moving Yankee through the cohesive links, J
WORK_PRESCRIBED = 1  # work of prescribed-velocity particles (reel, clamps), J
DISSIPATED_AXIAL = 2  # axial dashpots, eq. 2.2
DISSIPATED_BENDING = 3  # viscous bending, eq. 2.5
DISSIPATED_FRICTION = 4  # Coulomb friction at the blade and in self-contact
WORK_WALL_NORMAL = 5  # work of the (implicit) blade penalty normal force
DISSIPATED_BACKGROUND = 6  # mass-proportional relaxation damping (quasi-static runs)
WORK_PLASTIC = 7  # work of the plastic stresses (elastic part stored, the rest lost)
DISSIPATED_INTERLAYER = 8  # energy of inter-layer bonds at the instant they fail, eq. 3.7
SIZE = 9

NAMES = (
    "work_substrate",
    "work_prescribed",
    "dissipated_axial",
    "dissipated_bending",
    "dissipated_friction",
    "work_wall_normal",
    "dissipated_background",
    "work_plastic",
    "dissipated_interlayer",
)
