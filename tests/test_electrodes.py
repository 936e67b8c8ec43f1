"""Electrodes: the complete electrode model, its shunt limit, point electrodes, mesh import.

References: a bar with end-face electrodes has a uniform field for any contact impedance,
so R_2T = L / (sigma A) + (z_a + z_b) / A and R_4T = d / (sigma A) exactly (closed form)."""
import numpy as np
import pytest
import scipy.sparse as sp
from skfem import MeshTet

from fem.assemble import TissueOperators
from fem.electrodes import ElectrodeSystem
from fem.io import read_mesh
from fem.mesh import TissueMesh
from fem.solve import LinearSolver, SolverError

L, W, H, SIGMA = 0.05, 0.01, 0.008, 0.35
AREA = W * H


def bar_mesh(points_along=21):
    m = MeshTet.init_tensor(np.linspace(0, L, points_along), np.linspace(0, W, 5),
                            np.linspace(0, H, 4))
    half = np.where(m.p[0, m.t].mean(axis=0) < L / 2, 0, 1)
    tm = TissueMesh(m, ("muscle", "fat"), half,
                    electrodes={"V+": (0.0125, 0, H), "V-": (0.0375, W, 0)})
    tm.patches["A"] = tm.boundary_facets_where(lambda c: c[0] < 1e-9)
    tm.patches["B"] = tm.boundary_facets_where(lambda c: c[0] > L - 1e-9)
    tm.__post_init__()
    return tm


def bar_closed_form(zc_a, zc_b, sigma_a, sigma_b):
    z4 = 0.0125 / (sigma_a * AREA) + 0.0125 / (sigma_b * AREA)
    z2 = 0.025 / (sigma_a * AREA) + 0.025 / (sigma_b * AREA) + (zc_a + zc_b) / AREA
    return z4, z2


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("contact", [{}, {"A": 1e-3, "B": 3e-3}, {"A": 2e-3 - 5e-4j}])
def test_bar_four_terminal_unchanged_two_terminal_grows_by_contact(order, contact):
    ops = TissueOperators(bar_mesh(), order=order)
    gamma = {"muscle": SIGMA, "fat": 0.1}
    z = ElectrodeSystem(ops, contact).transfer_impedances(
        gamma, [("A", "B", "V+", "V-"), ("A", "B", "A", "B")])
    z4, z2 = bar_closed_form(contact.get("A", 0), contact.get("B", 0), SIGMA, 0.1)
    assert abs(z[0] - z4) / z4 < 1e-10
    assert abs(z[1] - z2) / abs(z2) < 1e-10


def test_bar_reciprocity_and_complex_admittivity():
    ops = TissueOperators(bar_mesh(), order=1)
    es = ElectrodeSystem(ops, {"A": 1e-3})
    gamma = {"muscle": SIGMA + 0.02j, "fat": 0.1 + 0.01j}
    z = es.transfer_impedances(gamma, [("A", "B", "V+", "V-"), ("A", "B", "A", "B")])
    z4, z2 = bar_closed_form(1e-3, 0, gamma["muscle"], gamma["fat"])
    assert abs(z[0] - z4) / abs(z4) < 1e-10 and abs(z[1] - z2) / abs(z2) < 1e-10


@pytest.fixture(scope="module")
def skin_patches():
    """A two-layer block with four small patches on the resistive top layer: the current
    under each patch is not uniform, so the CEM is exercised for real."""
    m = MeshTet.init_tensor(np.linspace(-0.03, 0.03, 31), np.linspace(-0.01, 0.01, 11),
                            np.concatenate([np.linspace(-0.02, -0.004, 5)[:-1],
                                            np.linspace(-0.004, 0, 5)]))
    top = (m.p[2, m.t].mean(axis=0) > -0.002).astype(int)
    tm = TissueMesh(m, ("muscle", "skin"), top)
    for name, x in (("I+", -0.015), ("V+", -0.005), ("V-", 0.005), ("I-", 0.015)):
        tm.patches[name] = tm.boundary_facets_where(
            lambda c, x=x: (np.abs(c[0] - x) < 2.5e-3) & (np.abs(c[1]) < 2.5e-3) & (c[2] > -1e-9))
    tm.__post_init__()
    return TissueOperators(tm, order=2)


def test_shunt_limit_and_contact_terms_on_patches(skin_patches):
    gamma = {"muscle": 0.35, "skin": 0.01}
    configs = [("I+", "I-", "V+", "V-"), ("I+", "I-", "I+", "I-")]
    shunt = ElectrodeSystem(skin_patches).transfer_impedances(gamma, configs)
    # z_c -> 0 converges linearly to the shunt (perfect conductor) solution
    gaps = []
    for tiny in (1e-5, 1e-6):
        z = ElectrodeSystem(skin_patches, {n: tiny for n in skin_patches.tmesh.patches}
                            ).transfer_impedances(gamma, configs, method="direct")
        gaps.append(np.abs(z - shunt) / np.abs(shunt))
    assert np.all(gaps[1] < 1e-4) and np.all(gaps[1] < 0.2 * gaps[0])


def test_coarse_space_merges_each_perfect_conductor_patch(skin_patches):
    """The P1 coarse space of the p-multigrid merges a shunt patch's vertices into one
    unknown, as the fine space merges its dofs: the coarse Galerkin matrix is then no
    denser than that of the operators without electrodes (kept apart, every patch vertex
    coupled with every vertex next to the patch), it interpolates constants, and the
    AMG-preconditioned solve equals the direct one."""
    gamma = {"muscle": 0.35, "skin": 0.01 + 0.02j}
    es = ElectrodeSystem(skin_patches)
    cs = es.coarse_space()
    mesh = skin_patches.tmesh.mesh
    on_patches = np.unique(np.concatenate([mesh.facets[:, skin_patches.tmesh.patch(n)].ravel()
                                           for n in skin_patches.tmesh.patches]))
    assert cs.shape == (es.n_field, mesh.nvertices - on_patches.size + 4)
    assert np.allclose(cs.sum(axis=1), 1.0)
    a = es.matrix({t: abs(g) for t, g in gamma.items()}, 2)
    p = skin_patches.coarse_space()
    plain = (p.T @ skin_patches.matrix({t: abs(g) for t, g in gamma.items()}, 2) @ p).tocsr()
    assert (cs.T @ a @ cs).tocsr().nnz <= plain.nnz
    configs = [("I+", "I-", "V+", "V-"), ("I+", "V+", "V-", "I-")]
    amg = es.transfer_impedances(gamma, configs, method="amg", tol=1e-12)
    direct = es.transfer_impedances(gamma, configs, method="direct")
    assert np.max(np.abs(amg - direct) / np.abs(direct)) < 1e-9


def _uniform_flux_two_terminal(ops, gamma, plus, minus):
    """The 'gap model' (uniform current density under each patch, potential averaged over
    it), computed with the operators alone: an upper bound for the CEM (Thomson)."""
    from fem.solve import solve
    es = ElectrodeSystem(ops)
    flux = {n: np.asarray(es.patch_mass[n].sum(axis=1)).ravel() / es.patch_area[n]
            for n in (plus, minus)}
    a = ops.matrix(gamma, 2).tolil()
    pin = np.setdiff1d(np.arange(ops.ndofs), np.concatenate(list(es.patch_dofs.values())))[0]
    a[pin, :] = 0
    a[:, pin] = 0
    a[pin, pin] = 1
    b = flux[plus] - flux[minus]
    b[pin] = 0
    u, _ = solve(a.tocsr(), b, method="direct")
    return float(flux[plus] @ u - flux[minus] @ u)


def test_contact_impedance_bounds_on_resistive_layer(skin_patches):
    """Thomson's principle: sum z/A <= Z_2T(z) - Z_2T(0) <= sum z/A + (Z_gap - Z_2T(0)),
    the upper bound reached as z grows (the current under the patches becomes uniform)."""
    gamma = {"muscle": 0.35, "skin": 2.73e-4}
    configs = [("I+", "I-", "V+", "V-"), ("I+", "I-", "I+", "I-")]
    es0 = ElectrodeSystem(skin_patches)
    shunt = es0.transfer_impedances(gamma, configs)
    gap = _uniform_flux_two_terminal(skin_patches, gamma, "I+", "I-")
    contact_per_z = sum(1 / es0.patch_area[n] for n in ("I+", "I-"))
    assert gap > shunt[1]
    for zc in (1e-2, 1.0, 100.0):
        cem = ElectrodeSystem(skin_patches, {n: zc for n in skin_patches.tmesh.patches}
                              ).transfer_impedances(gamma, configs, method="direct")
        growth = cem[1] - shunt[1]
        assert zc * contact_per_z * (1 - 1e-9) <= growth <= (zc * contact_per_z
                                                            + gap - shunt[1]) * (1 + 1e-9)
    excess = growth - zc * contact_per_z
    assert abs(excess - (gap - shunt[1])) / (gap - shunt[1]) < 0.02


def test_point_electrodes_match_closed_form_bar_potential():
    tm = bar_mesh()
    ops = TissueOperators(tm, order=1)
    # current through the end faces, potential read at two vertices: homogeneous bar
    z = ElectrodeSystem(ops).transfer_impedances({"muscle": SIGMA, "fat": SIGMA},
                                                 [("A", "B", "V+", "V-")])
    assert abs(z[0] - 0.025 / (SIGMA * AREA)) < 1e-9 * z[0]


def test_electrode_bad_input():
    tm = bar_mesh()
    ops = TissueOperators(tm, order=1)
    with pytest.raises(ValueError, match="contact_impedance"):
        ElectrodeSystem(ops, {"A": -1.0})
    with pytest.raises(ValueError, match="not patch electrodes"):
        ElectrodeSystem(ops, {"Q": 1.0})
    es = ElectrodeSystem(ops)
    with pytest.raises(ValueError, match="not on the mesh"):
        es.transfer_impedances({"muscle": 1, "fat": 1}, [("A", "X", "V+", "V-")])
    with pytest.raises(ValueError, match="both drive and sense"):
        es.transfer_impedances({"muscle": 1, "fat": 1}, [("V+", "V-", "V+", "V-")])
    with pytest.raises(ValueError, match="no admittivity"):
        es.transfer_impedances({"muscle": 1}, [("A", "B", "V+", "V-")])
    with pytest.raises(ValueError, match="conductivity > 0"):
        es.transfer_impedances({"muscle": 1, "fat": -0.1}, [("A", "B", "V+", "V-")])
    with pytest.raises(ValueError, match="sum to zero"):
        es.solve({"muscle": 1, "fat": 1}, [{"A": 1.0}])
    with pytest.raises(ValueError, match="no surface facets"):
        TissueMesh(tm.mesh, tm.tissue_names, tm.tissue, patches={"E": np.array([], int)})
    interior = np.setdiff1d(np.arange(tm.mesh.facets.shape[1]), tm.mesh.boundary_facets())[:3]
    with pytest.raises(ValueError, match="not on the mesh boundary"):
        TissueMesh(tm.mesh, tm.tissue_names, tm.tissue, patches={"E": interior})
    with pytest.raises(ValueError, match="not a mesh vertex"):
        ElectrodeSystem(TissueOperators(TissueMesh(tm.mesh, tm.tissue_names, tm.tissue,
                                                   electrodes={"P": (0.001, 0.0011, 0)}), 1))


def test_solver_that_does_not_converge_raises():
    ops = TissueOperators(bar_mesh(61), order=2)
    a = ops.matrix({"muscle": 1.0, "fat": 1.0}) + 1e-3 * sp.eye(ops.ndofs)
    with pytest.raises(SolverError, match="iterations"):
        LinearSolver(a, method="amg", tol=1e-14, maxiter=2).solve(np.ones(a.shape[0]))


def write_gmsh_bar(path):
    import gmsh
    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        occ = gmsh.model.occ
        left = occ.addBox(0, 0, 0, L / 2, W, H)
        right = occ.addBox(L / 2, 0, 0, L / 2, W, H)
        occ.fragment([(3, left)], [(3, right)])
        occ.synchronize()
        gmsh.model.addPhysicalGroup(3, [left], 7, name="muscle")
        gmsh.model.addPhysicalGroup(3, [right], 9, name="fat")
        faces = {}
        for dim, tag in gmsh.model.getEntities(2):
            x = occ.getCenterOfMass(dim, tag)[0]
            if x < 1e-9:
                faces["A"] = tag
            elif x > L - 1e-9:
                faces["B"] = tag
        gmsh.model.addPhysicalGroup(2, [faces["A"]], 1, name="A")
        gmsh.model.addPhysicalGroup(2, [faces["B"]], 2, name="B")
        gmsh.option.setNumber("Mesh.MeshSizeMax", 2.5e-3)
        gmsh.model.mesh.generate(3)
        gmsh.write(str(path))
    finally:
        gmsh.finalize()


def test_gmsh_mesh_import_with_named_tissues_and_patches(tmp_path):
    path = tmp_path / "bar.msh"
    write_gmsh_bar(path)
    tm = read_mesh(path, electrodes=None)
    assert set(tm.tissue_names) == {"muscle", "fat"} and set(tm.patches) == {"A", "B"}
    ops = TissueOperators(tm, order=1)
    es = ElectrodeSystem(ops, {"A": 1e-3, "B": 1e-3})
    assert abs(es.patch_area["A"] - AREA) < 1e-12
    z = es.transfer_impedances({"muscle": SIGMA, "fat": 0.1}, [("A", "B", "A", "B")])
    assert abs(z[0] - bar_closed_form(1e-3, 1e-3, SIGMA, 0.1)[1]) / z[0] < 1e-9


def test_mesh_import_bad_input(tmp_path):
    import meshio
    path = tmp_path / "bar.msh"
    write_gmsh_bar(path)
    mesh = meshio.read(path)
    with pytest.raises(ValueError, match="no tissue name"):
        read_mesh(mesh, tissues={7: "muscle"})
    with pytest.raises(ValueError, match="no triangles"):
        read_mesh(mesh, surfaces={1: "A", 99: "E"})
    with pytest.raises(ValueError, match="does not exist"):
        read_mesh(tmp_path / "missing.msh")
    no_tets = meshio.Mesh(mesh.points, [c for c in mesh.cells if c.type == "triangle"])
    with pytest.raises(ValueError, match="no tetrahedra"):
        read_mesh(no_tets)
    tm = read_mesh(mesh, surfaces={})
    with pytest.raises(ValueError, match="not defined on this mesh"):
        tm.patch("A")
