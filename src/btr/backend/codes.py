"""Integer codes shared by the kernels and the Python layer.

Support markers are negative so that a support entry ``>= 0`` is always the
index of a particle.
"""

# entries of ``Packing.supports``
NONE = -1
FLOOR = -2
WALL_X_LOW = -3
WALL_X_HIGH = -4
WALL_Y_LOW = -5  # 3D only
WALL_Y_HIGH = -6
DRUM_WALL = -7  # the wall of a drum (a circle in 2D, a cylinder in 3D)
#: the most negative marker
LOWEST_MARKER = DRUM_WALL

# the motion the decision of either kernel chooses next
FALL = 0
ROLL = 1   # 2D: roll on one partner; 3D: roll on one support sphere
ROLL1 = ROLL
ROLL2 = 2  # 3D: roll on two supports (a groove)
STABLE = 3

# kernel return status
OK = 0
GROW_RANGE = 1  # a particle comes to rest outside the columns of an open floor
GROW_CAPACITY = 2  # a surface column is full
MAX_EVENTS = 3  # a particle did not come to rest within the event bound
OVERLAP = 4  # internal consistency guard: an overlap beyond round-off appeared
TOO_MANY_CONTACTS = 5
STUCK = 6  # a particle made no progress for many events (a defect of the engine)
BUFFER_FULL = 7  # the candidate buffer of the 3D kernel is too small

# kinds of the entries of a recorded path (see ``Simulation.deposit(record_paths=...)``)
PATH_START = 0   # where the particle enters (height +inf)
PATH_FALL = 1    # the end of a vertical fall
PATH_ROLL = 2    # the end of a roll on one partner
PATH_REST = 3    # the final position
PATH_GROOVE = 4  # 3D: the end of a roll on two supports (a groove)
