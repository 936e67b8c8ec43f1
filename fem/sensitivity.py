"""Volume impedance density by reciprocity: where in the body a four-electrode reading lives.

With unit current driven through the drive pair (field u1) and, separately, through the
sense pair (u2), reciprocity (Geselowitz; Supplementary Discussion 5.4, eq. 38-39) gives the
transfer impedance as a volume integral,

    Z = U1(V+) - U1(V-) = x2^T A x1 = sum_e int_e gamma grad u1 . grad u2 dV  (+ boundary),

and the volume impedance density K = gamma^-1 (J1/I1).(J2/I2) = gamma grad u1 . grad u2
(ohm/m^3).  The discrete identity is exact: the element contributions c_e = int_e K dV sum
to Z up to the linear solver's tolerance, plus two boundary terms where the model has them:
the far-field Robin term of a truncated domain (``exterior``: the body beyond the mesh) and
the contact layers of complete-electrode-model patches (``contact``).  VRD = Re K and
VXD = Im K; a tissue's resistance (reactance) contribution is the sum of Re c_e (Im c_e)
over its elements.  The sensitivity volume at a threshold q is the set of elements whose
signed contributions reach q of the elements' total, taken in order of decreasing
|VRD| (|VXD| for the reactance), regardless of sign (the paper's voxel rule; see
`Sensitivity.volume_mask`); its extents are measured in a frame (length, width, depth) that
the caller gives (e.g. the skin's frame under a montage).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from skfem import Functional
from skfem.helpers import dot, grad

from .electrodes import ElectrodeSystem
from .mesh import tet_volumes

QUANTITIES = ("resistance", "reactance")


@Functional
def _gradient_product(w):
    return dot(grad(w["a"]), grad(w["b"]))


def element_gradient_products(basis, u1: np.ndarray, u2: np.ndarray) -> np.ndarray:
    """int_e grad u1 . grad u2 dV for every element (complex fields: bilinear, no
    conjugate), by the basis' quadrature (exact for Lagrange fields of any order)."""
    def elemental(a, b):
        return _gradient_product.elemental(basis, a=basis.interpolate(a),
                                           b=basis.interpolate(b))
    r1, r2 = np.real(u1), np.real(u2)
    out = elemental(r1, r2).astype(complex if np.iscomplexobj(u1) or np.iscomplexobj(u2)
                                   else float)
    if np.iscomplexobj(u1) or np.iscomplexobj(u2):
        i1, i2 = np.imag(u1), np.imag(u2)
        out += -elemental(i1, i2) + 1j * (elemental(r1, i2) + elemental(i1, r2))
    return out


@dataclass
class Sensitivity:
    """Element contributions of one (I+, I-, V+, V-) configuration, with unit currents.

    ``contribution`` (n_elements,) complex ohm: c_e = int_e K dV; ``volume`` m^3;
    ``region`` (n_elements,) index into ``region_names``; ``exterior``, ``contact``: the
    boundary terms (ohm); ``impedance``: Z from the electrode potentials (ohm);
    ``u_drive``, ``u_sense``: the two solves' potentials at every dof (V per A);
    ``vertex_dofs``: the dof of every mesh vertex (their values at the vertices)."""
    configuration: tuple
    region_names: tuple
    region: np.ndarray
    contribution: np.ndarray
    volume: np.ndarray
    exterior: complex
    contact: complex
    impedance: complex
    u_drive: np.ndarray
    u_sense: np.ndarray
    vertex_dofs: np.ndarray

    @property
    def density(self) -> np.ndarray:
        """K per element (ohm/m^3): the element's contribution over its volume (its mean
        density); VRD = density.real, VXD = density.imag."""
        return self.contribution / self.volume

    @property
    def total(self) -> complex:
        """Sum of every term: equals ``impedance`` (the reciprocity identity)."""
        return complex(self.contribution.sum() + self.exterior + self.contact)

    def identity_error(self) -> tuple[float, float]:
        """|Re(total - Z)| / |Re Z| and |Im(total - Z)| / |Im Z|."""
        d = self.total - self.impedance
        return (abs(d.real) / max(abs(self.impedance.real), 1e-300),
                abs(d.imag) / max(abs(self.impedance.imag), 1e-300))

    def by_region(self) -> dict[str, complex]:
        """{region: sum of c_e} (ohm), plus ``exterior`` / ``contact`` where not zero."""
        sums = np.zeros(len(self.region_names), complex)
        np.add.at(sums, self.region, self.contribution)
        present = np.bincount(self.region, minlength=len(self.region_names)) > 0
        out = {name: complex(s) for name, s, here in zip(self.region_names, sums, present)
               if here}
        if self.exterior != 0:
            out["exterior"] = complex(self.exterior)
        if self.contact != 0:
            out["contact"] = complex(self.contact)
        return out

    def contributions_table(self) -> list[dict]:
        """Rows {tissue, resistance_ohm, reactance_ohm, resistance_percent,
        reactance_percent}, percent of Re Z and Im Z, largest resistance first, and a last
        row ``total`` (the sum of the rows)."""
        z = self.impedance

        def row(name, c):
            return {"tissue": name, "resistance_ohm": c.real, "reactance_ohm": c.imag,
                    "resistance_percent": _percent(c.real, z.real),
                    "reactance_percent": _percent(c.imag, z.imag)}
        rows = sorted((row(name, c) for name, c in self.by_region().items()),
                      key=lambda r: -abs(r["resistance_ohm"]))
        return rows + [row("total", self.total)]

    def part(self, quantity: str) -> np.ndarray:
        """Re c_e for "resistance", Im c_e for "reactance"."""
        if quantity not in QUANTITIES:
            raise ValueError(f"quantity = {quantity!r}: allowed {', '.join(QUANTITIES)}")
        return self.contribution.real if quantity == "resistance" else self.contribution.imag

    def volume_mask(self, threshold: float = 0.95, quantity: str = "resistance") -> np.ndarray:
        """The elements whose signed ``quantity`` reaches ``threshold`` of the elements'
        total (bool mask), taken in order of decreasing |density| regardless of sign (where
        the density has one sign: the smallest such volume).  On the paper's voxels (equal
        volumes) this is its order of decreasing |K_i v_i|; on a graded mesh ordering by
        |c_e| would favour big elements and depend on the mesh, ordering by density does
        not."""
        if not 0 < threshold <= 1:
            raise ValueError(f"threshold = {threshold!r}: allowed range (0, 1]")
        part = self.part(quantity)
        order = np.argsort(-np.abs(part / self.volume), kind="stable")
        running = np.cumsum(part[order]) / part.sum()
        reached = np.flatnonzero(running >= threshold * (1 - 1e-12))
        count = int(reached[0]) + 1 if reached.size else part.size
        mask = np.zeros(part.size, bool)
        mask[order[:count]] = True
        return mask

    def share(self, mask: np.ndarray, quantity: str = "resistance") -> float:
        """Fraction of the elements' total ``quantity`` carried by the elements in mask."""
        part = self.part(quantity)
        return float(part[mask].sum() / part.sum())


def _percent(part: float, whole: float) -> float:
    """100 part / whole; NaN for a zero whole (the reactance of a purely resistive model)."""
    return 100 * part / whole if whole != 0 else float("nan")


def extents(mesh, mask: np.ndarray, origin=(0, 0, 0), axes=np.eye(3)) -> np.ndarray:
    """Extents (m) along the three rows of ``axes`` (unit vectors: length, width, depth) of
    the vertices of the elements in ``mask``, measured from ``origin``."""
    axes = np.asarray(axes, float).reshape(3, 3)
    if not np.any(mask):
        return np.zeros(3)
    nodes = np.unique(mesh.t[:, np.asarray(mask, bool)])
    local = axes @ (mesh.p[:, nodes] - np.asarray(origin, float).reshape(3, 1))
    return local.max(axis=1) - local.min(axis=1)


def _contact_term(system: ElectrodeSystem, s1, s2) -> complex:
    """The contact layers' share of x2^T A x1: sum_l (1/z_l) int_l (U1 - u1)(U2 - u2)."""
    total = 0j
    u1, u2 = s1.u, s2.u
    for name in system.cem:
        mass = system.patch_mass[name]
        e1, e2 = s1.electrode_potential(name), s2.electrode_potential(name)
        b = np.asarray(mass.sum(axis=1)).ravel()
        energy = (e1 * e2 * system.patch_area[name] - e1 * (b @ u2) - e2 * (b @ u1)
                  + u1 @ (mass @ u2))
        total += energy / system.contact[name]
    return complex(total)


def _exterior_term(system: ElectrodeSystem, gamma: dict, u1, u2, order: int) -> complex:
    """The far-field Robin term's share: sum_t gamma_t k u2^T R_t u1."""
    return complex(sum(complex(gamma[t]) * order * (u2 @ (r @ u1))
                       for t, r in system.ops.robin.items()))


def sensitivity(system: ElectrodeSystem, gamma: dict, configuration,
                far_field_order: int = 2, tol: float = 1e-10,
                method: str = "auto") -> Sensitivity:
    """Element contributions of ``configuration`` (I+, I-, V+, V-) on ``system``'s mesh for
    admittivities ``gamma`` {region: S/m}: two solves, unit current through each pair."""
    conf = tuple(configuration)
    if len(conf) != 4 or conf[0] == conf[1] or conf[2] == conf[3]:
        raise ValueError(f"configuration {conf}: expected (I+, I-, V+, V-) with I+ != I- "
                         f"and V+ != V-")
    driven_points = {conf[0], conf[1]} & {conf[2], conf[3]} & set(system.vertex_dof)
    if driven_points:
        raise ValueError(f"configuration {conf}: point electrode(s) {sorted(driven_points)} "
                         f"both drive and sense; the density is infinite there")
    drive, sense = {conf[0]: 1.0, conf[1]: -1.0}, {conf[2]: 1.0, conf[3]: -1.0}
    s1, s2 = system.solve(gamma, [drive, sense], far_field_order, tol, method)
    ops = system.ops
    tmesh = ops.tmesh
    u1, u2 = s1.u, s2.u
    gamma_of_region = np.array([complex(gamma.get(name, np.nan)) for name in tmesh.tissue_names])
    contribution = gamma_of_region[tmesh.tissue] * element_gradient_products(ops.basis, u1, u2)
    contribution = contribution.astype(complex)
    impedance = complex(s1.electrode_potential(conf[2]) - s1.electrode_potential(conf[3]))
    return Sensitivity(conf, tuple(tmesh.tissue_names), tmesh.tissue.copy(), contribution,
                       tet_volumes(tmesh.mesh),
                       _exterior_term(system, gamma, u1, u2, far_field_order),
                       _contact_term(system, s1, s2), impedance, u1, u2,
                       np.asarray(ops.basis.nodal_dofs[0]))
