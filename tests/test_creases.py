"""The robust crease detector on shapes with known creases, and its exact creases."""

from __future__ import annotations

import numpy as np
import pytest

from tests.grids import grid
from voroskel.datasets import shapes, truth
from voroskel.datasets.metrics import Evaluator
from voroskel.mesh.adjacency import Topology
from voroskel.params import CreaseParams
from voroskel.robust import creases
from voroskel.robust.linalg import sym3_eigenvalues, sym3_eigenvector
from voroskel.robust.noise import estimate_noise


def detect(V: np.ndarray, F: np.ndarray) -> tuple[creases.Creases, np.ndarray]:
    mesh = Topology.from_arrays(V, F)
    return creases.detect_creases(mesh, estimate_noise(mesh)), mesh.ev


def noisy(V: np.ndarray, pct: float, seed: int = 0) -> np.ndarray:
    diag = float(np.linalg.norm(np.ptp(V, axis=0)))
    return V + np.random.default_rng(1000 * seed + 7).normal(size=V.shape) * (pct / 100 * diag)


def scores(t, V_judge: np.ndarray, edges: np.ndarray, found: creases.Creases) -> dict:
    ev = Evaluator(t, V_judge, edges, 2.0)
    return {**ev.scores(found.ridge, found.ravine),
            **ev.matched_scores(found.ridge, found.ravine)}


# --- known answers ------------------------------------------------------------------


def test_the_lens_crease_is_one_ridge_loop() -> None:
    V, F, t = truth.lens_case()
    found, edges = detect(V, F)
    s = scores(t, V, edges, found)
    assert s["f1_matched"] > 0.98 and s["f1"] > 0.98
    assert not found.ravine.any()
    # exactly the rim: its vertices are the crease ring, z = 0 at radius sin 60°
    on = np.flatnonzero(found.crease_vertices)
    assert len(on) == 96 and found.ridge.sum() == 96
    assert np.abs(V[on, 2]).max() < 1e-12
    assert np.allclose(np.hypot(V[on, 0], V[on, 1]), np.sin(np.pi / 3))
    assert found.strength[on].min() > CreaseParams().seed_strength
    assert found.strength.shape == (len(V),) and found.ridge.shape == (len(edges),)


def test_the_twin_crease_is_a_ravine() -> None:
    V, F, t = truth.twin_case()
    found, edges = detect(V, F)
    s = scores(t, V, edges, found)
    assert s["f1_matched_ravine"] > 0.98  # the concave seam
    assert not found.ridge.any()  # the smooth equators are not creases


def test_the_block_creases_are_found_and_typed() -> None:
    V, F, t = truth.block_case()
    found, edges = detect(V, F)
    s = scores(t, V, edges, found)
    assert s["f1_matched"] > 0.8 and s["f1"] > 0.85
    # ravines (the step corner, the counterbore floor) are the weak part: 0.45 clean
    assert s["f1_matched_ridge"] > 0.85 and s["f1_matched_ravine"] > 0.4


@pytest.mark.parametrize("make", [lambda: shapes.ellipsoid(3.0, 2.0, 1.0, level=4, seed=3),
                                  lambda: shapes.icosphere(4)],
                         ids=["ellipsoid", "sphere"])
def test_nothing_on_smooth_shapes(make) -> None:
    V, F = make()
    found, _ = detect(V, F)
    assert not found.ridge.any() and not found.ravine.any()


def test_the_noisy_lens_crease_is_still_found() -> None:
    V, F, t = truth.lens_case()
    Vn = noisy(V, 0.25)
    found, edges = detect(Vn, F)
    s = scores(t, V, edges, found)  # judged at the clean positions
    assert s["f1"] > 0.95 and s["f1_matched"] > 0.85
    assert not found.ravine.any()


def test_masks_index_the_openmesh_edges() -> None:
    import openmesh as om

    V, F, _ = truth.lens_case(n_rings=12, n_around=48)
    ev = om.TriMesh(V, F).ev_indices()
    mesh = Topology.from_arrays(V, F)
    assert np.array_equal(ev, mesh.ev)
    noise = estimate_noise(mesh)
    found = creases.detect_creases(mesh, noise)
    rim = np.abs(V[ev, 2]).max(axis=1) < 1e-12  # both ends on the crease ring
    assert np.array_equal(found.ridge, rim)
    # another edge order gives the same edges, in that order
    perm = np.random.default_rng(0).permutation(len(ev))
    shuffled = Topology(V=V, F=F, ev=mesh.ev[perm], ef=mesh.ef[perm],
                        face_normals=mesh.face_normals)
    again = creases.detect_creases(shuffled, noise)
    assert np.array_equal(again.ridge, found.ridge[perm])


def test_moving_and_scaling_the_mesh_changes_nothing() -> None:
    V, F, _ = truth.block_case()
    Vn = noisy(V, 0.25)
    a, _ = detect(Vn, F)
    b, _ = detect(3.0 * Vn + np.array([10.0, -4.0, 7.0]), F)
    assert np.array_equal(a.ridge, b.ridge) and np.array_equal(a.ravine, b.ravine)
    assert np.allclose(a.strength, b.strength, atol=1e-9)


# --- building blocks ----------------------------------------------------------------


def test_closed_form_eigen_solver_matches_eigh() -> None:
    rng = np.random.default_rng(3)
    A = rng.normal(size=(500, 3, 3))
    M = A @ A.transpose(0, 2, 1)
    M[:50] = np.einsum("ni,nj->nij", A[:50, 0], A[:50, 0]) + 1e-3 * np.eye(3)  # near-double
    S = np.stack([M[:, 0, 0], M[:, 1, 1], M[:, 2, 2], M[:, 0, 1], M[:, 0, 2], M[:, 1, 2]], 1)
    lam, vec = np.linalg.eigh(M)
    scale = lam[:, 2:]
    assert np.abs(sym3_eigenvalues(S) - lam).max() < 1e-7 * scale.max()
    assert np.all(np.abs(sym3_eigenvalues(S) - lam) <= 1e-7 * scale)
    v = sym3_eigenvector(S[50:], lam[50:, 2])
    assert np.abs(np.abs(np.einsum("ij,ij->i", v, vec[50:, :, 2])) - 1).max() < 1e-8


def test_the_wedge_fit_places_a_crease_and_knows_its_side() -> None:
    # two planes meeting at t = 0.5 (a convex ridge) and the same turned over (ravine)
    g = np.linspace(-2.5, 2.5, 21)
    t, s = (a.ravel() for a in np.meshgrid(g, g))
    keep = t * t + s * s <= 2.5 ** 2
    t, s = t[keep], s[keep]
    offsets = np.linspace(-2.0, 2.0, 33)
    p = CreaseParams()  # offsets from -2 to 2 in steps of 1/8
    for sign in (1.0, -1.0):
        z = sign * (0.3 * t - 0.6 * np.abs(t - 0.5) + 0.1 * s)
        fit = creases.fit_wedges(np.zeros(len(t), np.int64), t, s, z, np.ones(len(t)), 1, p)
        assert fit.offset[0] == pytest.approx(0.5)
        assert fit.slope[0] == pytest.approx(-0.6 * sign)
        assert fit.rss_wedge[0] < 1e-9 * fit.rss_quadric[0]
    # and the residual at every offset is that of a direct least-squares fit
    z = 0.3 * t - 0.6 * np.abs(t - 0.3) + 0.2 * s * s + np.sin(3 * s) * 0.01
    fit = creases.fit_wedges(np.zeros(len(t), np.int64), t, s, z, np.ones(len(t)), 1, p)
    rss = []
    for d in offsets:
        A = np.stack([np.ones_like(t), t, np.abs(t - d), s * s, s, s * t], 1)
        rss.append(np.sum((A @ np.linalg.lstsq(A, z, rcond=None)[0] - z) ** 2))
    assert fit.offset[0] == offsets[int(np.argmin(rss))]
    assert fit.rss_wedge[0] == pytest.approx(min(rss), rel=1e-6)
    A = np.stack([np.ones_like(t), t, t * t, s * s, s, s * t], 1)
    q = np.sum((A @ np.linalg.lstsq(A, z, rcond=None)[0] - z) ** 2)
    assert fit.rss_quadric[0] == pytest.approx(q, rel=1e-6)


# --- exact creases on clean meshes --------------------------------------------------


def test_dihedral_noise_matches_the_spread_of_noisy_angles() -> None:
    g = grid(39, 39, alternate=False)  # 40 x 40 vertices, unit spacing
    V, F = g.V, g.F
    inner = (g.ef >= 0).all(axis=1)
    sigma = 0.01
    pred = creases.dihedral_noise(V, F, g.ef, sigma)
    assert np.isinf(pred[~inner]).all()
    rng = np.random.default_rng(0)
    seen = []
    for _ in range(20):
        Vn = V + np.c_[np.zeros((len(V), 2)), rng.normal(size=len(V)) * sigma]
        r, v = creases.exact_creases(Topology.from_arrays(Vn, F), 0.0, CreaseParams())
        n = np.cross(Vn[F[:, 1]] - Vn[F[:, 0]], Vn[F[:, 2]] - Vn[F[:, 0]])
        n /= np.linalg.norm(n, axis=1)[:, None]
        f = g.ef[inner]
        seen.append(np.arccos(np.clip((n[f[:, 0]] * n[f[:, 1]]).sum(1), -1, 1)))
        assert not (r | v).any()  # noise of 0.01 never bends an edge by 30 degrees
    rms = np.sqrt(np.mean(np.concatenate(seen) ** 2))
    # the angle's RMS is the predicted standard deviation (a first-order model)
    assert rms == pytest.approx(np.mean(pred[inner]), rel=0.25)


def test_dihedral_noise_of_some_edges_is_that_of_all_edges_there() -> None:
    """exact_creases asks only for its candidates: each edge's value must not depend on
    which other edges (and so which faces) are asked for at the same time."""
    g = grid(19, 23, alternate=True)
    rng = np.random.default_rng(3)
    V = g.V + rng.normal(scale=0.05, size=g.V.shape)
    full = creases.dihedral_noise(V, g.F, g.ef, 0.01)
    for pick in (rng.random(len(g.ef)) < 0.05, (g.ef < 0).any(axis=1), np.arange(len(g.ef)) == 7):
        part = creases.dihedral_noise(V, g.F, g.ef[pick], 0.01)
        np.testing.assert_array_equal(part, full[pick])


def test_a_cube_has_twelve_exact_convex_creases() -> None:
    # a cube of 2 x 2 squares per face: 8 corners, 12 edge midpoints, 6 face centres
    import itertools

    pts = np.array(list(itertools.product((-1.0, 0.0, 1.0), repeat=3)))
    pts = pts[np.abs(pts).max(axis=1) == 1.0]  # the 26 surface points
    idx = {tuple(p): i for i, p in enumerate(pts)}
    faces = []
    for axis in range(3):
        for side in (-1.0, 1.0):
            u, w = [a for a in range(3) if a != axis]
            for a, b in itertools.product((-1.0, 0.0), repeat=2):
                def p(da: float, db: float, u=u, w=w, a=a, b=b, axis=axis, side=side
                      ) -> int:
                    q = [0.0, 0.0, 0.0]
                    q[axis], q[u], q[w] = side, a + da, b + db
                    return idx[tuple(q)]
                quad = [p(0, 0), p(1, 0), p(1, 1), p(0, 1)]
                faces += [[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]]
    F = np.array(faces)
    V = pts
    # orient every triangle outward (its normal along its face's axis and side)
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    c = V[F].mean(axis=1)
    F = np.where(((n * c).sum(axis=1) < 0)[:, None], F[:, ::-1], F)
    mesh = Topology.from_arrays(V, F)
    r, v = creases.exact_creases(mesh, 0.0, CreaseParams())
    assert r.sum() == 24 and not v.any()  # 12 cube edges, each of two mesh edges
    mid = V[mesh.ev[r]].mean(axis=1)
    assert (np.sort(np.abs(mid), axis=1)[:, 1:] == 1.0).all()  # on the cube's edges
    inside_out = Topology.from_arrays(V, F[:, ::-1])
    r_in, v_in = creases.exact_creases(inside_out, 0.0, CreaseParams())
    assert v_in.sum() == 24 and not r_in.any()  # inside out: concave


def test_clean_cad_creases_are_exact_and_noisy_ones_are_voted() -> None:
    V, F, t = truth.block_case()
    mesh = Topology.from_arrays(V, F)
    noise = estimate_noise(mesh)
    voted = creases.detect_creases(mesh, noise)
    best, fade = creases.prefer_exact(voted, mesh, noise)
    assert fade == 0.0  # clean: the exact creases whole
    s_voted = scores(t, V, mesh.ev, voted)["f1_matched"]
    s_best = scores(t, V, mesh.ev, best)["f1_matched"]
    assert s_best > 0.97 and s_best > s_voted + 0.05  # measured: 0.995 against 0.84
    assert best.crease_vertices.sum() == len(np.unique(mesh.ev[best.ridge | best.ravine]))
    noisy_mesh = Topology.from_arrays(noisy(V, 0.25), F)
    noise_n = estimate_noise(noisy_mesh)
    voted_n = creases.detect_creases(noisy_mesh, noise_n)
    again, fade_n = creases.prefer_exact(voted_n, noisy_mesh, noise_n)
    assert fade_n == 1.0 and again is voted_n


def test_exact_creases_fade_out_over_a_band_not_at_one_value() -> None:
    p = CreaseParams()
    gate = creases.exact_gate(p)
    assert gate == pytest.approx(np.radians(30.0) / 24.0)  # 0.0218
    at = [creases.band_position(x * gate, gate, p.exact_band) for x in (0.5, 0.8, 1.0, 1.2, 2)]
    assert at[0] == 0.0 and at[-1] == 1.0 and at[2] == pytest.approx(0.5)
    assert at[1] < at[2] < at[3]  # rising through the band
    # the length a piece needs grows without bound toward the noisy end
    lengths = [creases.fade_length(f, p) for f in (0.0, 0.25, 0.5, 0.75, 1.0)]
    assert lengths[0] == 0.0 and lengths[2] == p.exact_fade_length and np.isinf(lengths[4])
    assert lengths == sorted(lengths)
    # a band of width 1 is the old switch at the gate
    assert creases.band_position(gate, gate, 1.0) == 0.0
    assert creases.band_position(gate * (1 + 1e-12), gate, 1.0) == 1.0


def test_inside_the_band_only_long_exact_pieces_replace_the_voting() -> None:
    V, F, _ = truth.block_case()
    mesh = Topology.from_arrays(V, F)
    clean = estimate_noise(mesh)
    voted = creases.detect_creases(mesh, clean)
    whole, _ = creases.prefer_exact(voted, mesh, clean)
    p = CreaseParams()
    # the clean mesh as if its noise sat at the gate: half way through the band
    at_gate = type(clean)(sigma=creases.exact_gate(p) * clean.h_c, h=clean.h, h_c=clean.h_c)
    half, fade = creases.prefer_exact(voted, mesh, at_gate)
    assert fade == pytest.approx(0.5)
    ridge, ravine = creases.exact_creases(mesh, at_gate.sigma, p)
    used = (half.ridge | half.ravine) & (ridge | ravine)
    assert 0 < used.sum() <= (whole.ridge | whole.ravine).sum()
    # every exact edge used belongs to a piece at least fade_length long
    from voroskel.mesh.topology import connected_labels
    e = mesh.ev[ridge | ravine]
    label = connected_labels(e, len(V))[e[:, 0]]
    length = np.bincount(label, mesh.edge_lengths[ridge | ravine]) / clean.h_c
    assert (length[label[used[ridge | ravine]]] >= creases.fade_length(fade, p)).all()


def test_crease_frames_do_not_choose_between_equal_eigenvalues() -> None:
    # two sheets meeting at a right angle, equally weighted: the tensor's two largest
    # eigenvalues are equal, and only the mean normal says which direction is outward
    def tensor(*normals: np.ndarray) -> np.ndarray:  # (1, 6): xx yy zz xy xz yz
        return sum(np.outer(n, n)[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]] for n in normals)[None]

    n1, n2 = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    C = tensor(n1, n2)
    frame = creases.crease_frames(C, (n1 + n2)[None], n1[None])[0]
    along, across, normal = frame.T
    assert np.allclose(np.abs(along), [0, 1, 0])  # the crease line
    assert np.allclose(normal, (n1 + n2) / np.sqrt(2))  # the outward bisector
    assert np.allclose(np.cross(across, normal), along)  # right-handed
    # a sharp crease (120 degrees between the normals): still the bisector, where the
    # largest eigenvalue's vector is the direction across
    n2 = np.array([np.sin(np.radians(120)), 0.0, np.cos(np.radians(120))])
    C = tensor(n1, n2)
    normal = creases.crease_frames(C, (n1 + n2)[None], n1[None])[0][:, 2]
    assert np.allclose(normal, (n1 + n2) / np.linalg.norm(n1 + n2))


def test_scattered_folds_of_a_clean_scan_are_not_exact_creases() -> None:
    V, F = shapes.icosphere(4)
    rng = np.random.default_rng(3)
    spikes = rng.choice(len(V), 8, replace=False)
    V = V.copy()
    V[spikes] *= 1.15  # isolated folds: sharp dihedral angles, but no curves
    mesh = Topology.from_arrays(V, F)
    noise = estimate_noise(mesh)
    assert creases.exact_fade(noise, 0.0, CreaseParams()) == 0.0  # clean enough
    r, v = creases.exact_creases(mesh, noise.sigma, CreaseParams())
    assert (r | v).sum() >= 8 * 5  # the folds are there
    assert creases.single_edge_share(mesh.ev, r | v, len(V)) > 0.5
    voted = creases.detect_creases(mesh, noise)
    kept, fade = creases.prefer_exact(voted, mesh, noise)
    assert kept is voted and fade == 1.0


def test_single_edge_share_counts_single_edge_polylines() -> None:
    path = np.c_[np.arange(10), np.arange(1, 11)]  # one polyline of 10 edges
    bits = np.c_[np.arange(20, 40, 2), np.arange(21, 41, 2)]  # ten lone edges
    edges = np.vstack([path, bits])
    line = np.r_[np.ones(10, bool), np.zeros(10, bool)]
    assert creases.single_edge_share(edges, line, 41) == 0.0
    assert creases.single_edge_share(edges, ~line, 41) == 1.0
    assert creases.single_edge_share(edges, np.ones(20, bool), 41) == pytest.approx(10 / 11)
    assert creases.single_edge_share(edges, np.zeros(20, bool), 41) == 0.0
