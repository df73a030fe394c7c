"""The kernels' tolerances and limits, defined once for 2D and 3D.

All tolerances are relative (to a radius, a contact distance or a unit
vector) unless said otherwise. Why each has its value is said beside it; the
README's "Tolerances and limits" section has the measurements behind them.
"""

#: relative gap below which two surfaces are in contact
TOL_CONTACT = 1e-9
#: tolerance on products of unit vectors (direction tests)
TOL_DIRECTION = 1e-9
#: relative overlap treated as an internal error rather than round-off
OVERLAP_GUARD = 1e-6
#: the most contacts one particle may have at once
MAX_CONTACTS = 64
#: this many consecutive events without displacement stop the run with an error
MAX_STILL_EVENTS = 64

#: a balanced particle (on a top, or in 3D on a crest) leaves it in any
#: direction that rises at most this much at first order (rounding), and a
#: disk off a top by more rolls downhill only. Not larger: with 1e-9 a
#: particle stopped by a neighbour 1e-9 past the top crossed back to the
#: wall or neighbour on the other side, and back again, for ever. Not
#: smaller: normals carry the rounding of the coordinates (a level crest 10^4
#: radii from the origin tilts by up to 1e-11, and 1e-12 took it for a slope);
#: a crossing needs slopes of about 1e-9 r / (R + r), far above this unless
#: R / r > 50
TOL_LEVEL = 1e-11

# -- 2D only -----------------------------------------------------------------
#: an intersection this close (relative chord) to the start point is the
#: contact the disk is leaving, not a new one
TOL_START_CHORD = 1e-6

# -- 3D only -----------------------------------------------------------------
#: a sphere this close (horizontal part of its normal) to the exact top of
#: its support is balanced
TOL_TOP = 1e-9
#: a contact this close to tangent to a motion (|v . n|, rounding of contact
#: points within TOL_CONTACT) is decided by the curvature of the motion
TOL_TANGENT = 1e-6
#: a sphere contact pressed at most this much (|v . n|) by a circular motion
#: that curves away from it fast enough is passed: the rounding of contact
#: normals in crystals of equal spheres reaches 1e-6
TOL_PASS = 1e-5
#: two contact normals this close to parallel do not define a groove
TOL_PARALLEL = 1e-12
#: an intersection this close (angle along the circle) to the start point is
#: the contact the sphere is leaving, not a new one
TOL_START = 1e-9
#: the same, as progress tan(t / 2)
START_PROGRESS = 0.5 * TOL_START

# -- rigid clusters in 3D ------------------------------------------------------
#: an event that lowers the centre of mass by less than this (relative to the
#: body's smallest radius) is a creep step: its length is set by the contact
#: tolerance, not by the geometry (a motion that opens one contact meets the
#: next one, opened by the motion before, after it has travelled about
#: TOL_CONTACT / angle; seed 3000124 of the stress scan cycled through six
#: pivots, hinges and falls lowering g by 1e-9..2e-8 each, 100 000 events)
CREEP_DROP = 100.0 * TOL_CONTACT
#: this many creep steps in a row: the body is wedged, and the decision counts
#: every contact within JAM_GAP (relative gap): with all the contacts the
#: creep keeps opening and meeting again, no motion is feasible and it is held
CREEP_EVENTS = 32
#: the contact gap of a wedged body's decision and of the stability check
#: (a larger contact set only removes feasible motions, so every body the
#: kernel fixes, wedged or not, passes the check)
JAM_GAP = 100.0 * TOL_CONTACT

# -- the parallel 2D deposit -----------------------------------------------------
#: relative margin of the conflict test: a thousand times the contact
#: tolerance, far above the rounding of the path points and of the
#: distances, far below a diameter (a false conflict costs a recomputation)
CONFLICT_MARGIN = 1000.0 * TOL_CONTACT
