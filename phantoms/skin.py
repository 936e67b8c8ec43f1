"""Skin and electrode-contact models of a wrist phantom, selectable by name.

A `SkinSetup` pairs a skin model with a contact model and gives, at a frequency, the
admittivity overrides of the meshed skin layer (`SkinSetup.overrides`, for
``phantom.admittivities``) and the complete electrode model's contact impedance per patch
electrode (`SkinSetup.contact_impedance`, complex, ohm m^2).  Every parameter is taken from
the literature (docs/measured.md cites them), none is fitted to the paper's measurements.

Skin models (`SKIN_MODELS`):

- ``dry``: the meshed skin layer has Gabriel's dry-skin admittivity (today's phantoms, the
  paper's IT'IS "Skin"); no stratum-corneum term.
- ``layered``: the meshed skin layer is the viable epidermis and dermis, with Gabriel's
  wet-skin admittivity; the stratum corneum (SC), 22.6 um on the volar forearm (Egawa, Hirao
  & Takahashi 2007), is too thin to mesh and enters under each electrode as the per-area
  impedance of a thin layer crossed normally, z_sc = t_sc / gamma_sc.  Its admittivity
  gamma_sc is Gabriel's dry skin, whose in-vivo spectrum is dominated by the SC.  The SC's
  lateral conduction (t_sc |gamma_sc|, about 7e-8 S) is neglected, as is the SC between the
  electrodes: current crosses it only under them.

Contact models (`CONTACT_MODELS`, or a complex number in ohm m^2):

- ``none``: perfect contact, z_c = 0.
- ``rosell1988``: gel-coated unprepared skin, 220 ohm cm^2 at 100 kHz and 120 ohm cm^2 at
  1 MHz per unit area (Rosell et al. 1988), as a constant-phase element through both points,
  z = z_ref (f / f_ref)^-alpha exp(-i alpha pi / 2).  The value is that of the whole
  electrode-gel-skin interface, stratum corneum included: it *replaces* the SC term of the
  ``layered`` skin instead of adding to it.  On the ``dry`` skin, whose meshed layer stands
  for the SC already, it counts the SC twice (kept for comparison, docs/measured.md).
- a complex number, e.g. ``0.02-0.005j``: the electrode-skin interface alone, the same at
  every frequency; the ``layered`` skin adds its SC term in series.
"""
from __future__ import annotations

import cmath
import math
import numbers
from dataclasses import dataclass

from .tissues import admittivity

SKIN_MODELS = ("dry", "layered")
CONTACT_MODELS = ("none", "rosell1988")
#: the skin and contact model of the studies that compare with the paper's measured wrists
#: (``wrist-bioz pulse`` and ``cohort``): chosen from the literature, the closest of those to
#: the measurements (docs/measured.md, "Which model")
MEASURED_SKIN, MEASURED_CONTACT = "layered", "rosell1988"

#: stratum corneum thickness (m), volar forearm, confocal Raman (Egawa et al. 2007)
STRATUM_CORNEUM_THICKNESS = 22.6e-6
#: the tissue whose admittivity the stratum corneum takes (Gabriel dry skin)
STRATUM_CORNEUM_TISSUE = "skin"
#: the tissue of the meshed viable epidermis and dermis of the layered skin (Gabriel wet skin)
VIABLE_SKIN_TISSUE = "skin_wet"
#: Rosell et al. 1988: (frequency (Hz), |z| per area (ohm m^2)), 220 and 120 ohm cm^2
ROSELL_1988_POINTS = ((100e3, 220e-4), (1e6, 120e-4))
#: frequencies (Hz) where the constant-phase element through Rosell's two points is used:
#: a decade below the lower point at most (at 1 Hz Rosell measured 10 kohm-1 Mohm cm^2,
#: far above the element's extrapolation)
ROSELL_1988_RANGE = (10e3, 1e6)


def stratum_corneum_impedance(frequency: float,
                              thickness: float = STRATUM_CORNEUM_THICKNESS) -> complex:
    """Per-area impedance t_sc / gamma_sc (ohm m^2) of the stratum corneum crossed
    normally, gamma_sc = Gabriel dry skin at ``frequency`` (Hz)."""
    return complex(thickness / admittivity(STRATUM_CORNEUM_TISSUE, frequency))


def rosell1988_exponent() -> float:
    """alpha of the constant-phase element through Rosell's two points (about 0.263)."""
    (f1, z1), (f2, z2) = ROSELL_1988_POINTS
    return math.log(z1 / z2) / math.log(f2 / f1)


def rosell1988_impedance(frequency: float) -> complex:
    """Electrode-gel-skin impedance per area (ohm m^2) of Rosell et al. 1988 at
    ``frequency`` (Hz): |z| = z(100 kHz) (f / 100 kHz)^-alpha, phase -alpha 90 deg."""
    lo, hi = ROSELL_1988_RANGE
    f = float(frequency)
    if not (math.isfinite(f) and lo <= f <= hi):
        raise ValueError(f"contact = 'rosell1988' at frequency = {frequency!r} Hz: allowed "
                         f"range {lo:g} to {hi:g} Hz (the model's two points are 100 kHz "
                         f"and 1 MHz)")
    alpha = rosell1988_exponent()
    f_ref, z_ref = ROSELL_1988_POINTS[0]
    return z_ref * (f / f_ref) ** -alpha * cmath.exp(-1j * alpha * math.pi / 2)


def parse_contact(value) -> str | complex:
    """A contact model's name, or a complex z_c (ohm m^2) from a number or a string such as
    ``"0.02-0.005j"``; ValueError naming ``contact`` otherwise."""
    if isinstance(value, str):
        text = value.strip()
        if text in CONTACT_MODELS:
            return text
        try:
            value = complex(text.replace(" ", ""))
        except ValueError:
            raise ValueError(f"contact = {value!r}: allowed {', '.join(CONTACT_MODELS)} or a "
                             f"complex number (ohm m^2, e.g. 0.02-0.005j) with real part "
                             f">= 0") from None
    if isinstance(value, (bool,)) or not isinstance(value, numbers.Number):
        raise ValueError(f"contact = {value!r}: allowed {', '.join(CONTACT_MODELS)} or a "
                         f"complex number (ohm m^2) with real part >= 0")
    z = complex(value)
    if not cmath.isfinite(z) or z.real < 0:
        raise ValueError(f"contact = {value!r} ohm m^2: allowed a finite complex number with "
                         f"real part >= 0")
    return z


def contact_text(contact: str | complex) -> str:
    """A contact model as text: its name, or e.g. ``0.02-0.005j`` (ohm m^2)."""
    if isinstance(contact, str):
        return contact
    z = complex(contact)
    return f"{z.real:.12g}{z.imag:+.12g}j"


@dataclass(frozen=True)
class SkinSetup:
    """A skin model (``skin``, one of `SKIN_MODELS`) and a contact model (``contact``, one
    of `CONTACT_MODELS` or a complex z_c in ohm m^2, also as a string)."""
    skin: str = "dry"
    contact: str | complex = "none"

    def __post_init__(self):
        if self.skin not in SKIN_MODELS:
            raise ValueError(f"skin = {self.skin!r}: unknown; allowed: "
                             f"{', '.join(SKIN_MODELS)}")
        object.__setattr__(self, "contact", parse_contact(self.contact))

    @property
    def name(self) -> str:
        """``skin+contact``, e.g. ``layered+rosell1988`` or ``dry+(0.02-0.005j)``."""
        return f"{self.skin}+{self.contact}"

    @property
    def contact_includes_stratum_corneum(self) -> bool:
        """Whether the contact model's value is that of the skin with its SC (Rosell's)."""
        return self.contact == "rosell1988"

    def overrides(self, frequency: float) -> dict:
        """Admittivity overrides {tissue: gamma (S/m)} of the meshed skin layer at
        ``frequency`` (Hz), for ``phantom.admittivities``: {} for ``dry``."""
        if self.skin == "dry":
            return {}
        return {"skin": complex(admittivity(VIABLE_SKIN_TISSUE, frequency))}

    def stratum_corneum(self, frequency: float) -> complex:
        """The SC term (ohm m^2) under each electrode: t_sc / gamma_sc for the ``layered``
        skin unless the contact model includes the SC; else 0."""
        if self.skin == "dry" or self.contact_includes_stratum_corneum:
            return 0j
        return stratum_corneum_impedance(frequency)

    def interface(self, frequency: float) -> complex:
        """The contact model's own term (ohm m^2) at ``frequency`` (Hz)."""
        if self.contact == "none":
            return 0j
        if self.contact == "rosell1988":
            return rosell1988_impedance(frequency)
        return complex(self.contact)

    def contact_impedance(self, frequency: float, electrodes) -> dict[str, complex]:
        """{electrode: z_c (ohm m^2)}: the SC term in series with the contact model, the
        same for every patch electrode named in ``electrodes``."""
        z = self.stratum_corneum(frequency) + self.interface(frequency)
        return {name: z for name in electrodes}
