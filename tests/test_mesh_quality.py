"""Sliver removal (`phantoms.quality.remove_slivers`) on a Delaunay mesh from scipy with
many slivers: better worst quality, and the same regions, volumes, interfaces and
boundary."""
import numpy as np
import pytest
from scipy.spatial import Delaunay

from phantoms.quality import remove_slivers, signed_volumes, tet_quality


def _faces(t, region):
    """{sorted face: [regions of the tetrahedra that hold it]}."""
    out = {}
    for k in range(t.shape[1]):
        v = sorted(t[:, k].tolist())
        for skip in range(4):
            out.setdefault(tuple(v[:skip] + v[skip + 1:]), []).append(int(region[k]))
    return out


@pytest.fixture(scope="module")
def sliver_mesh():
    """A jittered 7^3 lattice (cospherical points: Delaunay makes slivers) in two regions."""
    rng = np.random.default_rng(0)
    g = np.linspace(0, 1, 7)
    p = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1)
    inner = np.all((p > 0) & (p < 1), axis=0)
    p[:, inner] += rng.normal(0, 0.01, (3, inner.sum()))
    t = Delaunay(p.T).simplices.T
    negative = signed_volumes(p, t) < 0
    t[:2, negative] = t[1::-1, negative]                # every one positive (or flat)
    region = (p[0, t].mean(axis=0) > 0.5).astype(int)
    return p, t, region


def test_slivers_are_removed_and_the_regions_keep_their_faces(sliver_mesh):
    p, t, region = sliver_mesh
    q = tet_quality(p, t)
    assert (q < 0.05).sum() > 100                       # the lattice's slivers
    p2, t2, region2 = remove_slivers(p, t, region, threshold=0.1)
    q2 = tet_quality(p2, t2)
    assert q2.min() > 0.05                              # measured 0.079 (before 0)
    assert np.array_equal(p2[:, :p.shape[1]], p)        # no vertex moved
    vol, vol2 = signed_volumes(p, t), signed_volumes(p2, t2)
    assert np.all(vol >= 0) and np.all(vol2 > 0)        # the new ones oriented alike
    for r in (0, 1):
        assert vol2[region2 == r].sum() == pytest.approx(vol[region == r].sum(), rel=1e-12)
    faces, faces2 = _faces(t, region), _faces(t2, region2)
    assert max(len(v) for v in faces2.values()) == 2    # conforming
    boundary = {f for f, r in faces.items() if len(r) == 1}
    interface = {f for f, r in faces.items() if len(set(r)) == 2}
    assert {f for f, r in faces2.items() if len(r) == 1} == boundary
    assert {f for f, r in faces2.items() if len(set(r)) == 2} == interface


def test_a_mesh_without_slivers_is_returned_unchanged(sliver_mesh):
    p, t, region = sliver_mesh
    keep = tet_quality(p, t) > 0.3
    out = remove_slivers(p, t[:, keep], region[keep], threshold=0.3)
    assert out[0] is p and np.array_equal(out[1], t[:, keep])
