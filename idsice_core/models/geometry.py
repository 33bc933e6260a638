"""Spacecraft configuration: layout, masses, inertia (Eq. 15) and mode presets.

The layout follows ``idsice_core.models.coordinate_frames``: n sails side by side along y_b, n/2 on each side
of the CubeSat, sail i spanning z in [-l/2, l/2], element 1 at z = +l/2 and element 2 at
z = -l/2. Defaults are the paper's design (section 3.1): a 1U CubeSat (a = 0.1 m) and four
2 m x 8 m sails. The paper's masses total 2 kg (Table 3) without a breakdown; the defaults
split them as m1 = 1.33 kg (1U), m2 = 0.0125 kg per element (an OT-16GA030PA-115 stepper
motor with bracket) and m4 = 0.57 kg for the frame. The paper's simulation takes the sails'
mass m3 as 0; here a sail weighs its film, :data:`SAIL_FILM_AREAL_DENSITY_KG_M2` times its
area l w (0.170 kg for a 2 m x 8 m sail), unless ``sail_mass_kg`` pins it, so bigger sails
weigh more.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from functools import cached_property

import numpy as np

from ..errors import ConfigurationError, check_non_negative, check_positive, check_range


class Mode(str, Enum):
    """Operating modes of IDSICE (paper section 3)."""

    CS = "CS"  #: compression and storage: sails folded on the CubeSat, frame folded
    OF = "OF"  #: orbital flight: deployed, every sail edge-on
    AC = "AC"  #: attitude control: element angles set by the allocator
    DO = "DO"  #: de-orbiting: every sail face-on


#: Largest number of sails accepted (keeps the loads arrays and the UI sane).
MAX_SAILS = 64

#: Density of the sail film, kg/m^3: polyimide, DuPont Kapton HN (datasheet H-38492), as the frame's wall.
SAIL_FILM_DENSITY_KG_M3 = 1420.0
#: Thickness of the sail film, m: Kapton HN's thinnest standard gauge, 30HN (0.3 mil, 7.5 um; datasheet H-38492).
SAIL_FILM_THICKNESS_M = 7.5e-6
#: Areal density of the sail film, kg/m^2: 1420 kg/m^3 x 7.5 um = 0.01065 (aluminising and seams neglected).
SAIL_FILM_AREAL_DENSITY_KG_M2 = SAIL_FILM_DENSITY_KG_M3 * SAIL_FILM_THICKNESS_M


@dataclass(frozen=True)
class Configuration:
    """Frozen geometry and mass description of an IDSICE spacecraft (SI units).

    n_sails: even, >= 2. cubesat_edge_m: a. sail_length_m: l (along z_b).
    sail_width_m: w (along y_b). cubesat_mass_kg: m1. element_mass_kg: m2, per element.
    sail_mass_kg: m3, per sail, or None: the film's, sail_areal_density_kg_m2 x l w
    (:attr:`sail_mass_each_kg`). frame_mass_kg: m4.
    """

    n_sails: int = 4
    cubesat_edge_m: float = 0.1
    sail_length_m: float = 8.0
    sail_width_m: float = 2.0
    cubesat_mass_kg: float = 1.33
    element_mass_kg: float = 0.0125
    sail_mass_kg: float | None = None
    frame_mass_kg: float = 0.57
    sail_areal_density_kg_m2: float = SAIL_FILM_AREAL_DENSITY_KG_M2

    def __post_init__(self) -> None:
        n = self.n_sails
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2 or n % 2 or n > MAX_SAILS:
            raise ConfigurationError(f"n_sails must be an even integer in [2, {MAX_SAILS}], got {n!r}", parameter="n_sails")
        check_range("cubesat_edge_m", self.cubesat_edge_m, 0.0, 10.0, low_inclusive=False, unit="m", error=ConfigurationError)
        check_range("sail_length_m", self.sail_length_m, 0.0, 1000.0, low_inclusive=False, unit="m", error=ConfigurationError)
        check_range("sail_width_m", self.sail_width_m, 0.0, 1000.0, low_inclusive=False, unit="m", error=ConfigurationError)
        check_positive("cubesat_mass_kg", self.cubesat_mass_kg, unit="kg", error=ConfigurationError)
        check_non_negative("element_mass_kg", self.element_mass_kg, unit="kg", error=ConfigurationError)
        if self.sail_mass_kg is not None:
            check_non_negative("sail_mass_kg", self.sail_mass_kg, unit="kg", error=ConfigurationError)
        check_range("sail_areal_density_kg_m2", self.sail_areal_density_kg_m2, 0.0, 1.0, unit="kg/m^2", error=ConfigurationError)
        check_non_negative("frame_mass_kg", self.frame_mass_kg, unit="kg", error=ConfigurationError)

    # --- layout -------------------------------------------------------------------------
    @property
    def n_elements(self) -> int:
        """Number of individually controllable elements, 2n."""
        return 2 * self.n_sails

    @cached_property
    def sail_centres_y_m(self) -> np.ndarray:
        """y_b of each sail's centre line, m, in increasing order (sail 0 is outermost left)."""
        a, w, half = self.cubesat_edge_m, self.sail_width_m, self.n_sails // 2
        right = a / 2 + (np.arange(1, half + 1) - 0.5) * w
        y = np.concatenate([-right[::-1], right])
        y.setflags(write=False)  # cached on a frozen object: keep it read-only
        return y

    @property
    def sail_centres_m(self) -> np.ndarray:
        """Sail centres in S_b, m, shape (n, 3)."""
        y = self.sail_centres_y_m
        return np.stack([np.zeros_like(y), y, np.zeros_like(y)], axis=1)

    @property
    def element_positions_m(self) -> np.ndarray:
        """Element (motor) positions in S_b, m, shape (2n, 3), in the flat element order."""
        y = np.repeat(self.sail_centres_y_m, 2)
        z = np.tile([self.sail_length_m / 2, -self.sail_length_m / 2], self.n_sails)
        return np.stack([np.zeros_like(y), y, z], axis=1)

    @property
    def sail_area_m2(self) -> float:
        """Area of one sail, l w, m^2."""
        return self.sail_length_m * self.sail_width_m

    @property
    def total_sail_area_m2(self) -> float:
        """Area of all sails, n l w, m^2 (the face-on drag area in DO mode)."""
        return self.n_sails * self.sail_area_m2

    @property
    def frame_width_m(self) -> float:
        """Width of the frame rectangle, a + n w, m (its height is l)."""
        return self.cubesat_edge_m + self.n_sails * self.sail_width_m

    @property
    def sail_mass_each_kg(self) -> float:
        """m3, the mass of one sail, kg: ``sail_mass_kg`` if pinned, else the film's areal density x l w."""
        if self.sail_mass_kg is not None:
            return float(self.sail_mass_kg)
        return self.sail_areal_density_kg_m2 * self.sail_area_m2

    @property
    def total_mass_kg(self) -> float:
        """m1 + 2n m2 + n m3 + m4, kg."""
        return self.cubesat_mass_kg + self.n_elements * self.element_mass_kg + self.n_sails * self.sail_mass_each_kg + self.frame_mass_kg

    # --- inertia --------------------------------------------------------------------------
    def inertia_kgm2(self) -> np.ndarray:
        """Principal moments [Jx, Jy, Jz] about the centre of mass, kg m^2, Eq. (15)."""
        a, l, w, n = self.cubesat_edge_m, self.sail_length_m, self.sail_width_m, self.n_sails
        m1, m2, m3, m4 = self.cubesat_mass_kg, self.element_mass_kg, self.sail_mass_each_kg, self.frame_mass_kg
        k = np.arange(1, n // 2 + 1)
        # Eq. (15): S = sum_k (m2 + m3/2) (a + (2k - 1) w)^2
        s_sum = float(np.sum((m2 + m3 / 2) * (a + (2 * k - 1) * w) ** 2))
        cube = m1 * a * a / 6
        jx = cube + s_sum + n * m2 * l * l / 2 + n * m3 * (l * l + w * w) / 12 + m4 * (l * l + (a + n * w) ** 2) / 12
        jy = cube + n * m2 * l * l / 2 + n * m3 * l * l / 12 + m4 * l * l / 12
        jz = cube + s_sum + n * m3 * w * w / 12 + m4 * (a + n * w) ** 2 / 12
        return np.array([jx, jy, jz])

    # --- modes ------------------------------------------------------------------------------
    def mode_deltas(self, mode: Mode | str) -> np.ndarray:
        """Element-angle preset for a mode, rad, shape (2n,).

        CS and OF: every element at +pi/2 (edge-on; in CS the sails are also folded, which
        the 3D view shows). AC: the OF preset, the allocator's starting point. DO: 0
        (face-on).
        """
        try:
            mode = Mode(mode)
        except ValueError as exc:
            raise ConfigurationError(f"mode must be one of CS, OF, AC, DO, got {mode!r}", parameter="mode") from exc
        value = 0.0 if mode is Mode.DO else np.pi / 2
        return np.full(self.n_elements, value)

    def scaled(self, scale: float) -> "Configuration":
        """The same design with sail length and width multiplied by sqrt(scale).

        ``scale`` multiplies the sail area, keeping the aspect ratio (Fig. 14's sail scale). A
        sail mass given by the film's areal density follows the area; a pinned ``sail_mass_kg`` stays.
        """
        from dataclasses import replace

        scale = float(check_positive("sail_scale", scale, error=ConfigurationError))
        root = np.sqrt(scale)
        return replace(self, sail_length_m=self.sail_length_m * root, sail_width_m=self.sail_width_m * root)


#: Inertia of the paper's Table 1, kg m^2, which the baseline scenario uses as an override.
PAPER_TABLE1_INERTIA_KGM2 = np.array([1.93, 1.55, 0.39])


def scaled_inertia_kgm2(inertia_kgm2, base: Configuration, scale: float) -> np.ndarray:
    """An inertia given for ``base`` (e.g. Table 1's), carried to the sails scaled by ``scale``, kg m^2.

    J(scale) = J * tr I15(base.scaled(scale)) / tr I15(base), with I15 the principal moments of
    Eq. (15) (:meth:`Configuration.inertia_kgm2`): the ratio of the geometry's sum of moments,
    2 int r^2 dm, one factor for the three axes. One factor keeps the given inertia's shape: Table 1
    is close to the triangle inequality's edge (Jx = 1.93 against Jy + Jz = 1.94 kg m^2), and
    Eq. (15)'s ratio axis by axis breaks it at scale 0.25 (Jx = 0.4901 > 0.4886). ``scale`` 1 gives
    ``inertia_kgm2`` itself.
    """
    scale = float(check_positive("sail_scale", scale, error=ConfigurationError))
    given = np.asarray(inertia_kgm2, dtype=float)
    if scale == 1.0:
        return given.copy()
    ratio = float(np.sum(base.scaled(scale).inertia_kgm2()) / np.sum(base.inertia_kgm2()))
    return given * ratio
