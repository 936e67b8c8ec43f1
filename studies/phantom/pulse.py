"""The heartbeat on a phantom: BP beats -> artery radius(t), blood conductivity(t) -> the
phantom FEM's Z(t) = R(t) + i X(t), through a surrogate fitted to a handful of FEM solves.

* `PhantomFem`: direct FEM of Z(radius, sigma_blood) for one meshed phantom, configuration,
  frequency, element order, admittivity ``overrides`` and ``contact_impedance``.  A radius
  is reached by morphing the phantom's mesh (of its nominal anatomy, radius r0) to it
  (`phantoms.morph`: one topology, no remeshing noise); the radial artery's blood is an
  affine term of its own (`studies.sweeps.compute.ConfigurationSystem` ``own_terms``; the
  veins keep Gabriel's blood), so all conductivities of one radius come from one greedy
  reduced basis (`studies.sweeps.compute.admittivity_solutions`), each certified to the
  full solve's tolerance.
* `PhantomSurrogate`: complex Z on a tensor Chebyshev grid of (radius, sigma_blood) nodes
  (`analytic.chebyshev`, first-kind points, default 3 x 3: degree 2 in each), evaluated
  vectorised; ``check(points)`` solves the FEM directly at other points (another morph and
  a full solve each) and states its error.  It interpolates: at its nodes it equals the FEM
  to solver tolerance.
* the drive (`pulse_beats`): BP beats (``source='abp'``: real beats of
  `studies.hemodynamic.abp` in the 7.1.2 windows; ``'generator'``:
  `studies.hemodynamic.beat_generator`), drawn as `studies.hemodynamic.dataset.source_beats`
  draws them (nominal parameters, each beat its own period), through
  `analytic.batch_forward.BatchForward` (the paper's 7.1.2 set-up: single elastic radial
  artery, pressure at the watch), whose ``radius`` and ``sigma_blood`` (beat, phase) arrays
  drive the surrogate.  The model's base radius (``radial_radius_base``: the radius at the
  reference mean pressure, 85 mmHg) is the phantom's own nominal artery radius r0, so no
  rescaling is needed; the blood conductivity is the model's (Maxwell-Fricke with
  orientation and deformation, about 0.66 S/m), not Gabriel's 0.70 S/m.
* the study (`run_pulse`): the surrogate is one point of a `studies.runner.PointStore` (its
  grid values and direct-check points are the point's result), so a rerun reuses it;
  outputs pulse.nc, summary.json and pulse.png.

Definitions (summary.json): ``baseline_R_ohm`` / ``baseline_X_ohm``: the mean of R / X over
all beats and phases; ``p2p_R_mohm_*``: per-beat max - min of R over the beat, mean and sd
over beats (mohm; likewise X); ``systolic_R_var_ohm2`` / ``diastolic_R_var_ohm2``: the variance
across beats of R at each beat's systolic phase (its BP maximum) and diastolic phase (its BP
minimum), ohm^2 (the sd in mohm beside it); ``surrogate_max_rel_error``: the largest
|R_surrogate - R_FEM| over the direct-check points, divided by the beats' mean peak-to-peak
R.  The surrogate's box (radius and conductivity ranges) covers the beats, snapped outward to
a lattice (``RADIUS_STEP`` r0, ``SIGMA_STEP`` S/m), so other beat sets of the same phantom
usually reuse the same stored surrogate.
"""
from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from analytic import chebyshev
from phantoms.skin import MEASURED_CONTACT, MEASURED_SKIN, SkinSetup, contact_text

#: version of how a surrogate is computed: part of its store key
METHOD_VERSION = 1
#: Chebyshev degrees (radius, blood conductivity): 3 x 3 FEM nodes
DEGREES = (2, 2)
#: direct FEM points at random (radius, sigma) in the box that state the surrogate's error
N_CHECKS = 3
#: lattice of the surrogate's box: radius in steps of this fraction of r0, sigma in S/m
RADIUS_STEP = 0.025
SIGMA_STEP = 0.025
SOURCES = ("abp", "generator")
#: Supplementary Table 7, Group 1, all, baseline trial: peak-to-peak R (mohm), mean and sd
MEASURED_P2P_R_MOHM = (32.69, 16.82)
MEASURED_BASELINE_R_OHM = (26.37, 5.49)
#: the study's montage (the smartwatch of the paper)
MONTAGE = "smartwatch"


# -- the FEM and its surrogate ---------------------------------------------------------------
class PhantomFem:
    """Direct FEM of Z(radius, sigma_blood) (ohm) of one phantom's configuration.

    ``phantom``: a meshed `phantoms.wrist.WristPhantom` (its anatomy's radial artery radius
    is r0, the mesh every radius is morphed from); ``frequency`` (Hz); ``order`` 1 or 2;
    ``overrides`` {tissue or region: sigma (S/m)} for the other tissues (e.g. a skin model);
    ``contact_impedance`` {electrode: z_c (ohm m^2)} (None: the montage's)."""

    def __init__(self, phantom, config: str, frequency: float, order: int = 2,
                 overrides: dict | None = None, contact_impedance: dict | None = None):
        from studies.sweeps import study as sweeps
        self.phantom, self.config, self.order = phantom, config, int(order)
        self.frequency = float(frequency)
        self.overrides = dict(overrides or {})
        self.contact_impedance = None if contact_impedance is None else dict(contact_impedance)
        anatomy = phantom.anatomy
        self.artery_region = anatomy.rounds()[sweeps.ARTERY][0]
        if self.artery_region in self.overrides:
            raise ValueError(f"overrides names {self.artery_region!r}, the artery's blood: "
                             "its conductivity is the surrogate's argument")
        self.r0 = float(anatomy.artery(sweeps.ARTERY).radius)
        phantom.admittivities(self.frequency, self.overrides)      # checks names, ranges
        self._systems: dict = {}
        self._sizes: dict | None = None
        self.solves = {"morphs": 0, "full_solves": 0, "seconds": 0.0}

    def system(self, radius: float):
        """The configuration system of the mesh morphed to ``radius`` (m); the last few are
        kept."""
        from phantoms.morph import morph_phantom
        from studies.sweeps import study as sweeps
        from studies.sweeps.compute import ConfigurationSystem
        key = float(radius)
        if key not in self._systems:
            if key == self.r0:
                mesh = self.phantom
            else:
                mesh = morph_phantom(self.phantom, sweeps.with_radial_artery(
                    self.phantom.anatomy, radius=key))
                self.solves["morphs"] += 1
            self._systems[key] = ConfigurationSystem(
                mesh, self.config, self.order, contact_impedance=self.contact_impedance,
                own_terms=(self.artery_region,))
            self._sizes = {"dofs": self._systems[key].dofs, "tets": self._systems[key].tets}
            while len(self._systems) > 2:
                self._systems.pop(next(iter(self._systems)))
        return self._systems[key]

    def coefficients(self, cs, sigma: float) -> np.ndarray:
        return cs.coefficients(self.frequency, {**self.overrides,
                                                self.artery_region: float(sigma)})

    def grid(self, radii, sigmas, log=None) -> np.ndarray:
        """Z (len(radii), len(sigmas)) complex, ohm: one morph per radius, one reduced basis
        over the conductivities (``log(text)``: a line per radius)."""
        from studies.sweeps.compute import admittivity_solutions
        t0 = time.perf_counter()
        out = np.empty((len(radii), len(sigmas)), dtype=complex)
        for i, r in enumerate(radii):
            if log is not None:
                log(f"FEM grid: radius {i + 1} of {len(radii)} ({r * 1e3:.4f} mm), "
                    f"{len(sigmas)} conductivities")
            cs = self.system(r)
            theta = np.array([self.coefficients(cs, s) for s in sigmas])
            x, info = admittivity_solutions(cs, theta)
            self.solves["full_solves"] += int(info["full_solves"])
            out[i] = [cs.impedance(x[:, j]) for j in range(len(sigmas))]
        self.solves["seconds"] += time.perf_counter() - t0
        return out

    def direct(self, radius: float, sigma: float) -> complex:
        """Z (ohm) of one full solve at (``radius`` m, ``sigma`` S/m)."""
        from studies.sweeps.compute import solve_system
        t0 = time.perf_counter()
        cs = self.system(radius)
        x, _, _ = solve_system(cs, self.coefficients(cs, sigma))
        self.solves["full_solves"] += 1
        self.solves["seconds"] += time.perf_counter() - t0
        return cs.impedance(x)

    @property
    def info(self) -> dict:
        if self._sizes is None:          # the sizes of any system built (one topology)
            self.system(self.r0)
        return {**self._sizes, "order": self.order,
                "mesh_hash": self.phantom.info.get("mesh_hash"),
                "min_quality": self.phantom.info.get("min_quality"),
                "artery_region": self.artery_region, "r0_m": self.r0}


def _range(name: str, value) -> tuple[float, float]:
    lo, hi = (float(v) for v in value)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise ValueError(f"{name} = {value!r}: allowed two finite numbers 0 < low < high")
    return lo, hi


@dataclass(frozen=True)
class PhantomSurrogate:
    """Complex Z(radius, sigma_blood) (ohm) as a tensor Chebyshev interpolant of FEM values
    ``values`` (degree_r + 1, degree_s + 1) on the first-kind Chebyshev nodes of
    ``radius_range`` (m) x ``sigma_range`` (S/m).  ``fem``: the `PhantomFem` it came from
    (needed by `check` only; None for a surrogate read back from a store)."""

    radius_range: tuple[float, float]
    sigma_range: tuple[float, float]
    values: np.ndarray
    fem: PhantomFem | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "radius_range", _range("radius_range", self.radius_range))
        object.__setattr__(self, "sigma_range", _range("sigma_range", self.sigma_range))
        v = np.asarray(self.values, dtype=complex)
        if v.ndim != 2 or min(v.shape) < 2 or not np.all(np.isfinite(v)):
            raise ValueError(f"values has shape {v.shape}: allowed a finite (n_r >= 2, "
                             "n_sigma >= 2) array on the Chebyshev nodes")
        object.__setattr__(self, "values", v)
        object.__setattr__(self, "_coef", chebyshev.coefficients_2d(v))

    @property
    def degrees(self) -> tuple[int, int]:
        return self.values.shape[0] - 1, self.values.shape[1] - 1

    @property
    def radii(self) -> np.ndarray:
        return chebyshev.nodes(*self.radius_range, self.degrees[0])

    @property
    def sigmas(self) -> np.ndarray:
        return chebyshev.nodes(*self.sigma_range, self.degrees[1])

    @classmethod
    def fit(cls, fem: PhantomFem, radius_range, sigma_range, degrees=DEGREES, log=None):
        """FEM values on the grid (``degrees`` + 1 radii by morphing x conductivities by the
        reduced basis) -> the surrogate."""
        dr, ds = (int(d) for d in degrees)
        if min(dr, ds) < 1:
            raise ValueError(f"degrees = {degrees!r}: allowed two integers >= 1")
        radii = chebyshev.nodes(*_range("radius_range", radius_range), dr)
        sigmas = chebyshev.nodes(*_range("sigma_range", sigma_range), ds)
        return cls(radius_range, sigma_range, fem.grid(radii, sigmas, log), fem)

    def __call__(self, radius, sigma_blood) -> np.ndarray:
        """Z (ohm, complex) at arrays ``radius`` (m) and ``sigma_blood`` (S/m) (broadcast);
        ValueError outside the box (no extrapolation beyond 1e-9 of its width)."""
        r, s = np.broadcast_arrays(np.asarray(radius, float), np.asarray(sigma_blood, float))
        for name, x, (lo, hi) in (("radius", r, self.radius_range),
                                  ("sigma_blood", s, self.sigma_range)):
            tol = 1e-9 * (hi - lo)
            if x.size and not (np.all(np.isfinite(x)) and x.min() >= lo - tol
                               and x.max() <= hi + tol):
                raise ValueError(f"{name} spans [{np.nanmin(x):.6g}, {np.nanmax(x):.6g}]: "
                                 f"outside the surrogate's range [{lo:.6g}, {hi:.6g}]")
        ba = chebyshev.basis(r.ravel(), *self.radius_range, self.degrees[0])
        bb = chebyshev.basis(s.ravel(), *self.sigma_range, self.degrees[1])
        return chebyshev.evaluate_2d(self._coef, ba, bb).reshape(r.shape)

    def check(self, points, scale: float | None = None) -> dict:
        """Direct FEM at ``points`` (k, 2) of (radius m, sigma S/m) against the surrogate:
        {radius, sigma, R_fem, X_fem, R_sur, X_sur, error_R_ohm, error_X_ohm} (lists) and,
        with ``scale`` (ohm, e.g. the beats' peak-to-peak R), ``max_rel_error`` =
        max |R_sur - R_fem| / scale."""
        if self.fem is None:
            raise ValueError("check needs the surrogate's PhantomFem (fem=None: read back "
                             "from a store; its stored checks are in the record)")
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"points has shape {pts.shape}: allowed (k, 2) (radius, sigma)")
        z_sur = self(pts[:, 0], pts[:, 1])
        z_fem = np.array([self.fem.direct(r, s) for r, s in pts])
        return check_errors(pts, z_fem, z_sur, scale)

    def record(self) -> dict:
        """The JSON-able grid (what a store keeps)."""
        return {"radius_range": list(self.radius_range), "sigma_range": list(self.sigma_range),
                "radii": self.radii.tolist(), "sigmas": self.sigmas.tolist(),
                "R_ohm": self.values.real.tolist(), "X_ohm": self.values.imag.tolist()}

    @classmethod
    def from_record(cls, rec: dict) -> "PhantomSurrogate":
        return cls(tuple(rec["radius_range"]), tuple(rec["sigma_range"]),
                   np.asarray(rec["R_ohm"]) + 1j * np.asarray(rec["X_ohm"]))


def check_errors(points, z_fem, z_sur, scale: float | None = None) -> dict:
    """The comparison `PhantomSurrogate.check` returns (also for stored checks)."""
    pts = np.asarray(points, dtype=float)
    z_fem, z_sur = np.asarray(z_fem, complex), np.asarray(z_sur, complex)
    out = {"radius": pts[:, 0].tolist(), "sigma": pts[:, 1].tolist(),
           "R_fem": z_fem.real.tolist(), "X_fem": z_fem.imag.tolist(),
           "R_sur": z_sur.real.tolist(), "X_sur": z_sur.imag.tolist(),
           "error_R_ohm": np.abs(z_sur.real - z_fem.real).tolist(),
           "error_X_ohm": np.abs(z_sur.imag - z_fem.imag).tolist()}
    if scale is not None:
        if not (math.isfinite(scale) and scale > 0):
            raise ValueError(f"scale = {scale!r} ohm: allowed range > 0")
        # no check points: no stated error (NaN), not a zero one
        nan = float("nan")
        out["max_rel_error"] = float(max(out["error_R_ohm"], default=nan) / scale)
        out["max_rel_error_X"] = float(max(out["error_X_ohm"], default=nan) / scale)
    return out


def stored_check_errors(checks: dict, scale: float) -> dict:
    """`check_errors` of a stored record's ``checks`` against ``scale`` (ohm)."""
    pts = np.column_stack([checks["radius"], checks["sigma"]]).reshape(-1, 2)
    return check_errors(pts, np.asarray(checks["R_fem"]) + 1j * np.asarray(checks["X_fem"]),
                        np.asarray(checks["R_sur"]) + 1j * np.asarray(checks["X_sur"]), scale)


def surrogate_box(radius, sigma, r0: float) -> tuple[tuple, tuple]:
    """(radius_range, sigma_range) covering the beats' ``radius`` and ``sigma`` arrays,
    snapped outward to the lattice (``RADIUS_STEP`` r0 about r0, ``SIGMA_STEP`` S/m)."""
    r, s = np.asarray(radius, float), np.asarray(sigma, float)
    step_r = RADIUS_STEP * r0
    lo_r = r0 + step_r * math.floor((r.min() - r0) / step_r - 1e-9)
    hi_r = r0 + step_r * math.ceil((r.max() - r0) / step_r + 1e-9)
    lo_s = SIGMA_STEP * math.floor(s.min() / SIGMA_STEP - 1e-9)
    hi_s = SIGMA_STEP * math.ceil(s.max() / SIGMA_STEP + 1e-9)
    if lo_r <= 0 or lo_s <= 0:
        raise ValueError(f"the beats' radius ({r.min():g} m) or blood conductivity "
                         f"({s.min():g} S/m) is too small for a surrogate box")
    c = lambda v: float(f"{v:.12g}")                                    # noqa: E731
    return (c(lo_r), c(hi_r)), (c(lo_s), c(hi_s))


# -- inputs ----------------------------------------------------------------------------------
def _int(name: str, value, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"{name} = {value!r} is outside the allowed range: integer >= {low}")
    return int(value)


@dataclass(frozen=True)
class PulseInputs:
    """What a pulse study takes, validated before any meshing (a bad value: ValueError
    naming the field).  ``phantom``: preset name or .toml; ``frequency`` (Hz); ``n`` beats;
    ``resolution``: a study resolution string (`studies.sweeps.study.mesh_resolution`);
    ``skin`` / ``contact``: the skin and contact models (``SKIN_MODELS``,
    ``CONTACT_MODELS``); ``data_dir``: ABP records (default ../shared/data/abp)."""

    phantom: str
    config: str = "a"
    frequency: float = 50e3
    order: int = 2
    source: str = "abp"
    n: int = 200
    resolution: str = "default"
    seed: int = 0
    skin: str = MEASURED_SKIN
    contact: str = MEASURED_CONTACT
    degrees: tuple = DEGREES
    n_checks: int = N_CHECKS
    data_dir: str | None = None

    def __post_init__(self):
        from phantoms import montage as montages
        from phantoms import presets, tissues
        from studies.sweeps import study as sweeps
        skin = SkinSetup(self.skin, self.contact)
        object.__setattr__(self, "contact", str(self.contact) if isinstance(
            skin.contact, str) else contact_text(skin.contact))
        if self.source not in SOURCES:
            raise ValueError(f"source = {self.source!r} is not one of {', '.join(SOURCES)}")
        _int("n", self.n, 1)
        _int("seed", self.seed, 0)
        _int("n_checks", self.n_checks, 0)
        if self.order not in (1, 2) or isinstance(self.order, bool):
            raise ValueError(f"order = {self.order!r}: allowed 1 or 2")
        degrees = tuple(self.degrees)
        if len(degrees) != 2 or any(_int("degrees", d, 1) > 8 for d in degrees):
            raise ValueError(f"degrees = {self.degrees!r}: allowed two integers from 1 to 8")
        object.__setattr__(self, "degrees", tuple(int(d) for d in degrees))
        f = self.frequency
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not math.isfinite(f):
            raise ValueError(f"frequency = {f!r} Hz is not a finite number")
        tissues.admittivity("muscle", float(f))                    # range check
        sweeps.mesh_resolution(self.resolution)
        anatomy = presets.load(self.phantom)
        montages.montage(MONTAGE, anatomy).configuration(self.config)
        anatomy.artery(sweeps.ARTERY)

    def anatomy(self):
        from phantoms import presets
        return presets.load(self.phantom)

    def r0(self) -> float:
        from studies.sweeps import study as sweeps
        return float(self.anatomy().artery(sweeps.ARTERY).radius)

    def materials(self) -> tuple[dict, dict | None]:
        """(admittivity overrides, contact impedance) of the skin and contact models."""
        from phantoms import montage as montages
        layout = montages.montage(MONTAGE, self.anatomy())
        return skin_materials(self.skin, self.contact, self.frequency,
                              [e.name for e in layout.electrodes])


# -- the drive -------------------------------------------------------------------------------
def pulse_beats(source: str, n: int, r0: float, seed: int = 0, data_dir=None,
                beats=None) -> dict:
    """BP beats -> {pressure, period, radius, sigma_blood, labels, info}: (n, n_phase) arrays
    (Pa, m, S/m), (n,) periods (s).  ``r0`` (m): the model's base radius (the phantom's)."""
    from analytic.batch_forward import BatchForward
    from studies.hemodynamic.dataset import source_beats
    p, period, labels, info = source_beats(source, n, data_dir, seed, "none", beats)
    out = BatchForward("local")(p, period, {"radial_radius_base": float(r0)},
                                resistance=False)
    return {"pressure": p, "period": period, "radius": out["radius"],
            "sigma_blood": out["sigma_blood"], "mean_radius": out["mean_radius"],
            "labels": labels, "info": info}


def beat_statistics(z: np.ndarray, pressure: np.ndarray) -> dict:
    """The summary numbers of Z (beat, phase) (see the module docstring)."""
    r, x = z.real, z.imag
    p2p_r, p2p_x = np.ptp(r, axis=1) * 1e3, np.ptp(x, axis=1) * 1e3
    rows = np.arange(r.shape[0])
    sys_r = r[rows, np.argmax(pressure, axis=1)]
    dia_r = r[rows, np.argmin(pressure, axis=1)]
    ddof = 1 if r.shape[0] > 1 else 0
    return {"baseline_R_ohm": float(r.mean()), "baseline_X_ohm": float(x.mean()),
            "p2p_R_mohm_mean": float(p2p_r.mean()), "p2p_R_mohm_sd": float(p2p_r.std(ddof=ddof)),
            "p2p_X_mohm_mean": float(p2p_x.mean()), "p2p_X_mohm_sd": float(p2p_x.std(ddof=ddof)),
            "systolic_R_var_ohm2": float(sys_r.var(ddof=ddof)),
            "diastolic_R_var_ohm2": float(dia_r.var(ddof=ddof)),
            "systolic_R_sd_mohm": float(sys_r.std(ddof=ddof) * 1e3),
            "diastolic_R_sd_mohm": float(dia_r.std(ddof=ddof) * 1e3),
            "systolic_X_var_ohm2": float(x[rows, np.argmax(pressure, axis=1)].var(ddof=ddof)),
            "diastolic_X_var_ohm2": float(x[rows, np.argmin(pressure, axis=1)].var(ddof=ddof))}


def pulse_components(surrogate, radius, sigma_blood) -> dict:
    """Mean peak-to-peak R (mohm) of the beats with one driver held at each beat's mean: the
    share of the pulse from the radius beat (``p2p_R_mohm_radius_only``) and from the blood
    conductivity beat (``p2p_R_mohm_sigma_only``)."""
    r, s = np.asarray(radius, float), np.asarray(sigma_blood, float)
    hold = lambda a: np.broadcast_to(a.mean(axis=1, keepdims=True), a.shape)
    p2p = lambda z: float(np.ptp(z.real, axis=1).mean() * 1e3)
    return {"p2p_R_mohm_radius_only": p2p(surrogate(r, hold(s))),
            "p2p_R_mohm_sigma_only": p2p(surrogate(hold(r), s))}


# -- the stored surrogate --------------------------------------------------------------------
def surrogate_point(inputs: PulseInputs, radius_range, sigma_range) -> dict:
    """The store point of a surrogate: everything its values depend on."""
    from studies.sweeps import study as sweeps
    overrides, contact = inputs.materials()
    c = sweeps.canonical
    return {"study": "pulse-surrogate", "method_version": METHOD_VERSION,
            "phantom": str(inputs.phantom), "preset_digest": sweeps.preset_digest(inputs.phantom),
            "montage": MONTAGE, "config": inputs.config, "frequency": c(inputs.frequency),
            "order": int(inputs.order), "resolution": str(inputs.resolution),
            "skin": inputs.skin, "contact": inputs.contact,
            "overrides": {k: _canonical_value(v) for k, v in sorted(overrides.items())},
            "contact_impedance": None if contact is None else
            {k: _canonical_complex(v) for k, v in sorted(contact.items())},
            "radius_range": [c(v) for v in radius_range],
            "sigma_range": [c(v) for v in sigma_range],
            "degrees": list(inputs.degrees), "n_checks": int(inputs.n_checks),
            "check_seed": int(inputs.seed)}


def _canonical_complex(value) -> list[float]:
    from studies.sweeps import study as sweeps
    z = complex(value)
    return [sweeps.canonical(z.real), sweeps.canonical(z.imag)]


def _canonical_value(value):
    """A real admittivity as a canonical float, a complex one as [re, im] (JSON keys)."""
    from studies.sweeps import study as sweeps
    return _canonical_complex(value) if isinstance(value, complex) else sweeps.canonical(value)


def check_points(radius_range, sigma_range, n: int, seed: int) -> np.ndarray:
    """``n`` random (radius, sigma) points, uniform in the box (seeded)."""
    rng = np.random.default_rng([seed, 7])
    u = rng.uniform(size=(n, 2))
    lo = np.array([radius_range[0], sigma_range[0]])
    hi = np.array([radius_range[1], sigma_range[1]])
    return lo + u * (hi - lo)


def fit_surrogate(anatomy, montage: str, resolution: str, config: str, frequency: float,
                  order: int, overrides: dict, contact: dict | None, radius_range, sigma_range,
                  degrees, n_checks: int, check_seed: int, log=None) -> dict:
    """Mesh ``anatomy`` with ``montage`` (a name, or a built `phantoms.montage.Montage`), fit
    its surrogate on the box and solve the direct checks: the stored record ({surrogate
    record, checks, mesh and cost numbers})."""
    from phantoms import montage as montages
    from studies.sweeps import study as sweeps
    from studies.sweeps.compute import build_phantom
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        from contextlib import nullcontext as threadpool_limits
    c0, t0 = time.process_time(), time.perf_counter()
    with threadpool_limits(1):
        layout = montage if isinstance(montage, montages.Montage) else montages.montage(
            montage, anatomy)
        phantom = build_phantom(anatomy, layout,
                                sweeps.mesh_resolution(resolution))
        mesh_s = time.perf_counter() - t0
        if log is not None:
            log(f"meshed: {phantom.info.get('tetrahedra')} tetrahedra ({mesh_s:.1f} s)")
        fem = PhantomFem(phantom, config, frequency, order, overrides, contact)
        sur = PhantomSurrogate.fit(fem, radius_range, sigma_range, degrees, log)
        grid_s = time.perf_counter() - t0 - mesh_s
        pts = check_points(radius_range, sigma_range, n_checks, check_seed)
        if log is not None and len(pts):
            log(f"{len(pts)} direct FEM checks (a morph and a full solve each)")
        checks = sur.check(pts) if len(pts) else check_errors(np.zeros((0, 2)), [], [])
    return {**sur.record(), "checks": checks, **fem.info,
            "tetrahedra": phantom.info.get("tetrahedra"),
            "vertices": phantom.info.get("vertices"),
            "morphs": fem.solves["morphs"], "full_solves": fem.solves["full_solves"],
            "mesh_s": round(mesh_s, 2), "grid_s": round(grid_s, 2),
            "check_s": round(time.perf_counter() - t0 - mesh_s - grid_s, 2),
            "cpu_s": round(time.process_time() - c0, 2)}


def compute_surrogate(task, store_root: str, log=None) -> None:
    """Runner compute function: mesh the task's phantom, fit its surrogate, solve the direct
    checks, store the point (a `studies.runner` compute function: `Task`, store root)."""
    from phantoms import presets
    from studies.runner import PointStore
    store = PointStore(store_root)
    for point in task.points:
        contact = point["contact_impedance"]
        store.put(point, fit_surrogate(
            presets.load(point["phantom"]), point["montage"], point["resolution"],
            point["config"], point["frequency"], point["order"],
            {k: complex(*v) if isinstance(v, list) else v
             for k, v in point["overrides"].items()},
            None if contact is None else {k: complex(*v) for k, v in contact.items()},
            point["radius_range"], point["sigma_range"], point["degrees"],
            point["n_checks"], point["check_seed"], log))


def phantom_pulse(anatomy, montage_name: str = MONTAGE, config: str = "a",
                  frequency: float = 50e3, order: int = 2, resolution: str = "default",
                  skin: str = MEASURED_SKIN, contact=MEASURED_CONTACT, source: str = "abp",
                  n_beats: int = 200,
                  seed: int = 0, data_dir=None, degrees=DEGREES, n_checks: int = N_CHECKS,
                  montage_offset: float = 0.0, log=None) -> dict:
    """The heartbeat on one anatomy (a `phantoms.anatomy.WristAnatomy`, e.g. a cohort
    member): its surrogate fitted and checked, driven by ``n_beats`` beats; the
    `beat_statistics` plus ``surrogate_max_rel_error``, the ``surrogate``'s record (its
    grid: Z of this anatomy at any radius and conductivity of its box), ``tets`` and the
    cost numbers.
    ``montage_offset`` (m): the watch moved off the radial artery, around the wrist."""
    from phantoms import montage as montages
    from studies.sweeps import study as sweeps
    options = {"offset": float(montage_offset)} if montage_offset else {}
    layout = montages.montage(montage_name, anatomy, **options)
    overrides, contact_impedance = skin_materials(skin, contact, frequency,
                                                  [e.name for e in layout.electrodes])
    r0 = float(anatomy.artery(sweeps.ARTERY).radius)
    drive = pulse_beats(source, n_beats, r0, seed, data_dir)
    radius_range, sigma_range = surrogate_box(drive["radius"], drive["sigma_blood"], r0)
    res = fit_surrogate(anatomy, layout, resolution, config, frequency, order,
                        overrides, contact_impedance, radius_range, sigma_range, degrees,
                        n_checks, seed, log)
    sur = PhantomSurrogate.from_record(res)
    z = sur(drive["radius"], drive["sigma_blood"])
    stats = {**beat_statistics(z, drive["pressure"]),
             **pulse_components(sur, drive["radius"], drive["sigma_blood"])}
    checks = res["checks"]
    scale = stats["p2p_R_mohm_mean"] * 1e-3
    error = (stored_check_errors(checks, scale)["max_rel_error"] if scale > 0
             else float("nan"))
    return {**stats, "surrogate_max_rel_error": error, "surrogate": sur.record(),
            "tets": res.get("tetrahedra"), "dofs": res.get("dofs"),
            "mesh_s": res.get("mesh_s"), "grid_s": res.get("grid_s"),
            "check_s": res.get("check_s"), "cpu_s": res.get("cpu_s")}


def skin_materials(skin: str, contact, frequency: float, electrodes
                   ) -> tuple[dict, dict | None]:
    """(admittivity overrides, contact impedance {electrode: z_c}) of a skin and contact
    model (`phantoms.skin.SkinSetup`): ``({}, None)`` for the dry skin with perfect
    contact, today's phantom."""
    setup = SkinSetup(skin, contact)
    if setup.skin == "dry" and setup.contact == "none":
        return {}, None
    return setup.overrides(frequency), setup.contact_impedance(frequency, electrodes)


# -- the study -------------------------------------------------------------------------------
def stored_surrogate(point: dict, store, log=None) -> tuple:
    """(`studies.runner.RunSummary`, record) of the surrogate ``point`` in the
    `studies.runner.PointStore` at ``store``: reused when stored (a bad record is
    quarantined and computed again), else computed in this process (the mesh cache of
    `studies.sweeps.compute.build_phantom` serves it) and stored."""
    from studies.runner import PointStore, RunSummary, Task, point_key
    t0 = time.time()
    ps = PointStore(store)
    ps.clean_stray()
    key = point_key(point)
    record = ps.get(key)
    if record is not None:
        return RunSummary(computed=0, reused=1, failed=0, wall_s=time.time() - t0), record
    (log or (lambda text: None))("meshing, fitting the surrogate and its direct checks")
    compute_surrogate(Task("pulse-surrogate", (point,)), str(ps.root), log)
    record = ps.get(key)
    if record is None:
        raise RuntimeError(f"the surrogate point {key} is not in the store {ps.root} after "
                           "its computation")
    return RunSummary(computed=1, reused=0, failed=0, wall_s=time.time() - t0), record


def run_pulse(inputs: PulseInputs, out, store=None, progress: bool = False, log=None,
              beats=None) -> dict:
    """The whole study: beats -> surrogate (stored) -> Z beats; writes ``out``/pulse.nc,
    summary.json, pulse.png.  Returns {"paths", "summary", "run"} (``run``: the
    `studies.runner.RunSummary`)."""
    from studies.io import check_output_folder
    log = log or (lambda text: None)
    out = check_output_folder(out)
    store = Path(store) if store is not None else out / "store"
    check_output_folder(store, "--store")
    t0 = time.perf_counter()
    r0 = inputs.r0()
    log(f"{inputs.n} {inputs.source} beats through the forward model (base radius "
        f"{r0 * 1e3:.3f} mm)")
    drive = pulse_beats(inputs.source, inputs.n, r0, inputs.seed, inputs.data_dir, beats)
    radius_range, sigma_range = surrogate_box(drive["radius"], drive["sigma_blood"], r0)
    point = surrogate_point(inputs, radius_range, sigma_range)
    log(f"surrogate of {inputs.phantom} ({inputs.resolution}, P{inputs.order}) on radius "
        f"{radius_range[0] * 1e3:.4f}-{radius_range[1] * 1e3:.4f} mm x sigma "
        f"{sigma_range[0]:.3f}-{sigma_range[1]:.3f} S/m")
    out.mkdir(parents=True, exist_ok=True)
    run, record = stored_surrogate(point, store, log)
    res = record["result"]
    sur = PhantomSurrogate.from_record(res)
    log("evaluating the beats")
    z = sur(drive["radius"], drive["sigma_blood"])
    stats = {**beat_statistics(z, drive["pressure"]),
             **pulse_components(sur, drive["radius"], drive["sigma_blood"])}
    scale = stats["p2p_R_mohm_mean"] * 1e-3
    checks = stored_check_errors(res["checks"], scale)
    summary = _summary(inputs, stats, checks, res, drive, radius_range, sigma_range, run,
                       time.perf_counter() - t0)
    ds = _dataset(z, drive, summary)
    paths = {"pulse": out / "pulse.nc", "summary": out / "summary.json",
             "figure": out / "pulse.png"}
    from studies.io import write_atomically
    write_atomically(paths["pulse"], lambda tmp: ds.to_netcdf(tmp))
    write_atomically(paths["summary"], lambda tmp: Path(tmp).write_text(
        json.dumps(summary, indent=2, default=str) + "\n"))
    plot_pulse(ds, summary, paths["figure"])
    return {"paths": paths, "summary": summary, "run": run}


def _summary(inputs, stats, checks, res, drive, radius_range, sigma_range, run, seconds):
    from studies.io import package_version
    return {
        **stats,
        "surrogate_max_rel_error": checks.get("max_rel_error", float("nan")),
        "surrogate_max_rel_error_X": checks.get("max_rel_error_X", float("nan")),
        "surrogate_max_error_R_mohm": 1e3 * max(checks["error_R_ohm"], default=0.0),
        "surrogate_max_error_X_mohm": 1e3 * max(checks["error_X_ohm"], default=0.0),
        "surrogate_checks": checks,
        "surrogate": {"radius_range_m": list(radius_range), "sigma_range_S_m": list(sigma_range),
                      "degrees": list(inputs.degrees), "radii_m": res["radii"],
                      "sigmas_S_m": res["sigmas"], "morphs": res.get("morphs"),
                      "full_solves": res.get("full_solves"), "mesh_s": res.get("mesh_s"),
                      "grid_s": res.get("grid_s"), "check_s": res.get("check_s"),
                      "cpu_s": res.get("cpu_s")},
        "beats": {"n": int(drive["pressure"].shape[0]),
                  "radius_m": [float(drive["radius"].min()), float(drive["radius"].max())],
                  "sigma_blood_S_m": [float(drive["sigma_blood"].min()),
                                      float(drive["sigma_blood"].max())],
                  "p2p_radius_um_mean": float(np.ptp(drive["radius"], axis=1).mean() * 1e6),
                  "p2p_sigma_mS_m_mean": float(np.ptp(drive["sigma_blood"], axis=1).mean() * 1e3),
                  "source_info": drive["info"]},
        "mesh": {"tetrahedra": res.get("tetrahedra"), "vertices": res.get("vertices"),
                 "dofs": res.get("dofs"), "mesh_hash": res.get("mesh_hash"),
                 "min_quality": res.get("min_quality"), "resolution": inputs.resolution},
        "element_order": inputs.order,
        "measured": {"p2p_R_mohm": list(MEASURED_P2P_R_MOHM),
                     "baseline_R_ohm": list(MEASURED_BASELINE_R_OHM),
                     "reference": "Supplementary Table 7, Group 1, all, baseline trial"},
        "inputs": {k: (list(v) if isinstance(v, tuple) else v)
                   for k, v in dataclasses.asdict(inputs).items()},
        "forward_model": {"model": "analytic.batch_forward.BatchForward",
                          "bp_location": "local", "radial_radius_base_m": inputs.r0(),
                          "parameters": "nominal (Supp. Table 1), each beat its own period"},
        "definitions": {
            "baseline": "mean of R (X) over all beats and phases",
            "p2p": "per beat max - min of R (X) over the beat; mean and sd over beats",
            "systolic/diastolic variance": "variance across beats of R at each beat's BP "
                                           "maximum / minimum phase (ohm^2)",
            "surrogate_max_rel_error": "max over the direct FEM check points of |R_sur - "
                                       "R_fem| / p2p_R_mohm_mean"},
        "points": {"computed": run.computed, "reused": run.reused},
        "seconds": round(seconds, 2), "package_version": package_version(),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")}


def _dataset(z, drive, summary):
    import xarray as xr
    dims = ("beat", "phase")
    n, ns = z.shape
    labels = drive["labels"]
    ds = xr.Dataset(
        {"R": (dims, z.real, {"units": "ohm", "long_name": "resistance"}),
         "X": (dims, z.imag, {"units": "ohm", "long_name": "reactance"}),
         "radius": (dims, drive["radius"], {"units": "m", "long_name": "artery radius"}),
         "sigma_blood": (dims, drive["sigma_blood"], {"units": "S/m"}),
         "bp": (dims, drive["pressure"], {"units": "Pa", "long_name": "blood pressure"}),
         "period": ("beat", drive["period"], {"units": "s"}),
         "p2p_R": ("beat", np.ptp(z.real, axis=1), {"units": "ohm"}),
         "p2p_X": ("beat", np.ptp(z.imag, axis=1), {"units": "ohm"})},
        coords={"phase": ("phase", np.arange(ns) / ns, {"units": "1",
                                                       "long_name": "t / period"}),
                "record": ("beat", np.asarray(labels["record"]).astype(str)),
                "source": ("beat", np.asarray(labels["source"]).astype(str))})
    ds.attrs.update(title="heartbeat on a phantom: FEM surrogate Z(radius, sigma_blood) "
                          "driven by BP beats",
                    summary=json.dumps({k: v for k, v in summary.items()
                                        if k != "surrogate_checks"}, default=str),
                    inputs=json.dumps(summary["inputs"], default=str),
                    package_version=summary["package_version"])
    return ds


def plot_pulse(ds, summary: dict, path: Path, n_beats: int = 5) -> None:
    """A few beats of R(t) and X(t) in sequence, and the histogram of peak-to-peak R against
    the measured Group 1 band."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from studies.io import write_atomically
    k = min(n_beats, ds.sizes["beat"])
    period = ds["period"].values[:k]
    start = np.concatenate([[0.0], np.cumsum(period)[:-1]])
    t = (start[:, None] + ds["phase"].values[None, :] * period[:, None]).ravel()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for ax, name, color in ((axes[0], "R", "tab:blue"), (axes[1], "X", "tab:red")):
        ax.plot(t, ds[name].values[:k].ravel(), color=color, lw=1.2)
        ax.set_xlabel("t (s)")
        ax.set_ylabel(f"{name} (ohm)")
        ax.set_title(f"{name}(t), first {k} beats ({summary['inputs']['source']})", fontsize=9)
        ax.ticklabel_format(axis="y", useOffset=False)
        bp = ax.twinx()
        bp.plot(t, ds["bp"].values[:k].ravel() / 133.322, color="0.6", lw=0.8)
        bp.set_ylabel("BP (mmHg)", color="0.5")
    ax = axes[2]
    p2p = ds["p2p_R"].values * 1e3
    m, s = MEASURED_P2P_R_MOHM
    ax.axvspan(max(m - s, 0), m + s, color="tab:green", alpha=0.2,
               label=f"measured {m} +- {s} mohm (Group 1)")
    ax.axvline(m, color="tab:green")
    ax.hist(p2p, bins=30, color="tab:blue", alpha=0.8,
            label=f"phantom {p2p.mean():.2f} +- {p2p.std():.2f} mohm")
    ax.set_xlabel("peak-to-peak R (mohm)")
    ax.set_ylabel("beats")
    ax.set_xlim(0, max(m + 2 * s, p2p.max() * 1.1))
    ax.legend(fontsize=8)
    ax.set_title(f"surrogate max error {summary['surrogate_max_rel_error'] * 100:.2g} % "
                 "of p2p R", fontsize=9)
    inp = summary["inputs"]
    fig.suptitle(f"{Path(str(inp['phantom'])).stem}, config {inp['config']}, "
                 f"{inp['frequency']:g} Hz, P{inp['order']}, {inp['resolution']} mesh "
                 f"({summary['mesh']['tetrahedra']} tets): baseline R = "
                 f"{summary['baseline_R_ohm']:.3f} ohm, X = {summary['baseline_X_ohm']:.3f} ohm",
                 fontsize=10)
    fig.tight_layout()
    write_atomically(path, lambda tmp: fig.savefig(tmp, format="png", dpi=100))
    plt.close(fig)
