"""The conventions of animkit, stated once.

Every docstring repeats the part it needs in short; this module is the reference.

Quaternions
    ``(..., 4)`` float64 arrays in glTF order **(x, y, z, w)**, scalar last.  A unit quaternion
    ``(u sin φ, cos φ)`` rotates by ``2φ`` about the unit axis ``u``.  ``q`` and ``-q`` are the
    same rotation.

Vectors and matrices
    Vectors are **column vectors**: ``p' = M @ p``.  Matrices are ``(..., 4, 4)`` or
    ``(..., 3, 3)`` float64 indexed ``M[row, col]``.  glTF stores matrices column-major: the
    loader transposes once, nowhere else.  The DirectX / row-vector form of a matrix is its
    transpose (``p'ᵀ = pᵀ Mᵀ``).

Coordinate systems
    Right-handed, +Y up, the camera looks down -Z (glTF / OpenGL).  Angles are radians, time is
    seconds.  The pipeline's spaces: model -> world -> camera (eye) -> clip -> NDC -> window.

Clip space and depth
    OpenGL's unless a function takes ``depth=``: ``"gl"`` maps z_ndc to [-1, 1], ``"dx"`` to
    [0, 1], ``"reversed"`` to [1, 0] (reversed-Z).  ``far=None`` or ``inf`` is an infinite far
    plane.

Window space
    OpenGL's rasterization rules: pixel centres at half-integers, window origin at the lower
    left, a sample on an edge shared by two triangles is drawn exactly once (top-left rule),
    depth in [0, 1].  Images are stored top row first (flipped once, at output).

Batching
    Every math function broadcasts over leading axes; there are no single/batch twin APIs.
"""

from __future__ import annotations

#: Component order of a quaternion array (glTF).
QUAT_ORDER = "xyzw"

#: Depth-range conventions accepted by ``depth=`` arguments.
DEPTH_MODES = ("gl", "dx", "reversed")

#: Rotation interpolation methods for LINEAR rotation channels.
ROTATION_METHODS = ("slerp", "nlerp", "matrix-slerp", "euler", "squad")

#: Interpolation modes of glTF animation samplers.
INTERPOLATIONS = ("STEP", "LINEAR", "CUBICSPLINE")

#: Animated node properties (glTF ``channel.target.path``).
TARGET_PATHS = ("translation", "rotation", "scale", "weights")
