"""The one quaternion module (px4_smc.frames): closed-form identities between its functions."""

import math

import numpy as np
import pytest

from px4_smc import frames as F

ANGLES = [(0.0, 0.0, 0.0), (0.3, -0.2, 1.1), (-1.2, 0.7, -2.9), (0.1, 1.4, 3.0)]


@pytest.mark.parametrize("eul", ANGLES)
def test_rotations_agree(eul):
    """Euler -> R, Euler -> q -> R (matrix and 9-tuple), R -> q and back, q -> Euler (scalar and array)."""
    R = F.rotation_matrix(*eul)
    q = F.euler_to_quat(*eul)
    assert np.allclose(F.quat_to_rotation(q), R, atol=1e-14)
    assert np.allclose(np.reshape(F.quat_to_dcm(tuple(q)), (3, 3)), R, atol=1e-14)
    q2 = np.array(F.dcm_to_quat(R.tolist()))
    assert min(np.max(np.abs(q2 - q)), np.max(np.abs(q2 + q))) < 1e-14  # the same rotation
    assert F.quat_to_euler(q) == pytest.approx(eul, abs=1e-12)
    roll, pitch, yaw = F.quats_to_euler(np.array([q, 2.0 * q]))  # normalised first
    assert np.allclose(roll, eul[0]) and np.allclose(pitch, eul[1]) and np.allclose(yaw, eul[2])
    v = (0.3, -1.0, 2.0)
    assert np.allclose(F.dcm_apply(F.quat_to_dcm(tuple(q)), v), R @ v, atol=1e-14)


def test_product_is_composition_of_rotations():
    a, b = F.euler_to_quat(0.3, -0.2, 1.1), F.euler_to_quat(-0.5, 0.4, -0.7)
    ab = F.quat_mul(tuple(a), tuple(b))
    assert np.allclose(F.quat_to_rotation(ab), F.quat_to_rotation(a) @ F.quat_to_rotation(b), atol=1e-14)
    assert np.allclose(F.quat_left_matrix(tuple(a)) @ b, ab, atol=1e-15)
    one = F.quat_mul(tuple(a), F.quat_conj(tuple(a)))
    assert one == pytest.approx((1.0, 0.0, 0.0, 0.0), abs=1e-15)
    assert F.quat_canonical((-0.5, 0.5, -0.5, 0.5)) == (0.5, -0.5, 0.5, -0.5)
    assert F.quat_normalise((-2.0, 0.0, 0.0, 0.0)) == (1.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("u,v", [((0.0, 0.0, 1.0), (0.6, 0.0, 0.8)), ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
                                 ((0.0, 0.0, 1.0), (0.0, 0.0, -1.0))])
def test_between_takes_u_to_v(u, v):
    q = F.quat_between(u, v)
    assert np.allclose(F.dcm_apply(F.quat_to_dcm(q), u), v, atol=1e-6)
    assert abs(sum(c * c for c in q) - 1.0) < 1e-12


def test_rotvec_is_the_exponential_map():
    q = F.quat_from_rotvec(0.0, 0.0, math.pi / 2)
    assert np.allclose(F.quat_to_rotation(q), F.rotation_matrix(0.0, 0.0, math.pi / 2), atol=1e-15)
    assert np.allclose(F.skew((1.0, 2.0, 3.0)) @ np.array([4.0, 5.0, 6.0]), np.cross([1, 2, 3], [4, 5, 6]))
