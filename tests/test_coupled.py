"""The coupled gearbox-fuselage model (Eq. 1) on a synthetic fuselage with known answers."""

import numpy as np
import pytest

from acsr_core.coupled import ModalFuselage, coupled_plant
from acsr_core.parameters import table1

MOUNTS = (39, 48, 46, 37)
A_PITCH, B_ROLL = 0.1035, 0.0995  # mount half-spacings along and across the fuselage (R)


def synthetic_fuselage(seed=0, mount_motion=True):
    """64 nodes with random mass-normalised-like shapes; mounts on a rectangle under the gearbox."""
    t = table1()
    rng = np.random.default_rng(seed)
    ids = np.arange(1, 65)
    xy = np.c_[rng.uniform(0.0, 1.4, 64), rng.uniform(-0.25, 0.25, 64)]
    for node, (sx, sy) in zip(MOUNTS, [(-1, -1), (1, -1), (1, 1), (-1, 1)]):
        xy[node - 1] = [t.x_GB + sx * A_PITCH, t.y_GB + sy * B_ROLL]
    phi = 0.1 * rng.normal(size=(64, 20))
    if not mount_motion:
        phi[[n - 1 for n in MOUNTS]] = 0.0
    return ModalFuselage(np.linspace(0.7, 6.4, 20), phi, ids, xy, MOUNTS)


@pytest.fixture(scope="module")
def model():
    return coupled_plant(synthetic_fuselage())


def test_sizes_and_names(model):
    sys = model.sys
    assert (sys.nstates, sys.ninputs, sys.noutputs) == (52, 5, 65)
    assert sys.input_labels == ["w", "u39", "u48", "u46", "u37"]
    assert sys.output_labels == [f"z{i}" for i in range(65)]


def test_six_zero_eigenvalues_and_23_damped_pairs(model):
    lam = np.linalg.eigvals(model.sys.A)
    small = np.abs(lam) < 1e-6
    assert small.sum() == 6
    assert np.all(lam[~small].real < 0)
    assert (lam[~small].imag > 0).sum() == 23


def test_rigid_fuselage_limit_gives_hand_derived_gearbox_frequencies():
    # No elastic motion at the mounts: the gearbox heaves, pitches and rolls on four springs
    # against the rigid fuselage: omega^2 = k (1/m_1 + 1/m_2) for each of the three motions.
    t = table1()
    model = coupled_plant(synthetic_fuselage(mount_motion=False))
    lam, _ = model.modes()
    k_heave, k_pitch, k_roll = 4 * t.K_i, 4 * t.K_i * A_PITCH**2, 4 * t.K_i * B_ROLL**2
    expected = [
        np.sqrt(k_pitch * (1 / t.I_GB + 1 / t.I_yyF)),
        np.sqrt(k_roll * (1 / t.I_GB + 1 / t.I_xxF)),
        np.sqrt(k_heave * (1 / t.m_GB + 1 / t.m_F)),
    ]
    np.testing.assert_allclose(np.abs(lam[:3]), expected, rtol=1e-10)
    # and the elastic modes are untouched: frequencies omega_k, damping ratio beta_F
    elastic = lam[3:]
    np.testing.assert_allclose(np.sort(np.abs(elastic)), np.linspace(0.7, 6.4, 20), rtol=1e-10)
    np.testing.assert_allclose(-elastic.real / np.abs(elastic), t.beta_F, rtol=1e-8)


def _rigid_modes(model):
    """The assembly's rigid-body heave, pitch and roll (no mount stretch) as 26-vectors."""
    t = model.table
    modes = np.zeros((26, 3))
    modes[[0, 3], 0] = 1.0  # heave of both bodies
    modes[[1, 4], 1] = 1.0  # pitch (x_GB = x_F, so no relative heave)
    modes[[2, 5], 2] = 1.0  # roll
    assert t.x_GB == t.x_F and t.y_GB == t.y_F
    return modes


def test_rigid_modes_are_null_modes_of_K_and_uncontrollable_from_u(model):
    rigid = _rigid_modes(model)
    np.testing.assert_allclose(model.K @ rigid, 0.0, atol=1e-12)
    np.testing.assert_allclose(model.mount_arms @ rigid, 0.0, atol=1e-15)
    # internal forces do no work on a rigid motion: modal forces vanish
    np.testing.assert_allclose(rigid.T @ model.B_u, 0.0, atol=1e-14)
    # Kalman rank: the rigid part (6 states) is not reachable from u, 46 states are
    A, B = model.sys.A, model.sys.B
    ctrb_u = np.hstack([np.linalg.matrix_power(A, k) @ B[:, 1:] for k in range(52)])
    assert np.linalg.matrix_rank(ctrb_u, tol=1e-8 * np.linalg.norm(ctrb_u)) <= 46
    # the hub load reaches the rigid heave (its line passes through the c.g.: no rigid pitch or roll)
    assert abs(rigid[:, 0] @ model.B_w) == pytest.approx(1.0)
    assert abs(rigid[:, 1] @ model.B_w) == abs(rigid[:, 2] @ model.B_w) == 0.0


def test_load_path_isolation_at_4_per_rev(model):
    # The hub load reaches the fuselage only through the four mounts, where the actuators act:
    # some actuator forces zero every fuselage node at once, and the gearbox then moves as a free mass.
    t, sys = model.table, model.sys
    s = 1j * t.omega0
    G = sys.C @ np.linalg.solve(s * np.eye(52) - sys.A, sys.B)
    P1, P2 = G[1:, 0] * t.F_z, G[1:, 1:]
    u, *_ = np.linalg.lstsq(P2, -P1, rcond=None)
    assert np.linalg.norm(P1 + P2 @ u) <= 1e-10 * np.linalg.norm(P1)
    z0 = G[0, 0] * t.F_z + G[0, 1:] @ u
    assert abs(z0) * t.omega0**2 * t.m_GB == pytest.approx(t.F_z, rel=1e-9)


def test_bad_input():
    fus = synthetic_fuselage()
    with pytest.raises(ValueError, match="mount nodes"):
        ModalFuselage(fus.omega, fus.phi_z, fus.node_ids, fus.xy, (39, 48, 46, 99))
    with pytest.raises(ValueError, match="positive"):
        ModalFuselage(-fus.omega, fus.phi_z, fus.node_ids, fus.xy, MOUNTS)
    with pytest.raises(ValueError, match="phi_z must have shape"):
        ModalFuselage(fus.omega, fus.phi_z[:, :5], fus.node_ids, fus.xy, MOUNTS)
    with pytest.raises(ValueError, match="mount_xy"):
        coupled_plant(fus, mount_xy=np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"\[99\]"):
        fus.rows([1, 99])
