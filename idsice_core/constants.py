"""Physical constants, SI units, with their sources."""

from __future__ import annotations

#: Earth's gravitational parameter, m^3/s^2 (WGS-84 / EGM-96).
MU_EARTH = 3.986004418e14
#: Earth's equatorial radius, m (WGS-84).
R_EARTH = 6378137.0
#: Earth's flattening (WGS-84).
FLATTENING_EARTH = 1.0 / 298.257223563
#: Second zonal harmonic J2 (EGM-96, unnormalised).
J2_EARTH = 1.08262668e-3
#: Earth's rotation rate, rad/s (IERS, sidereal).
OMEGA_EARTH = 7.2921150e-5

#: Boltzmann constant, J/K (CODATA 2018, exact).
K_BOLTZMANN = 1.380649e-23
#: Molar gas constant, J/(mol K) (CODATA 2018, exact).
R_GAS = 8.314462618
#: Atomic mass constant, kg (CODATA 2018).
AMU = 1.66053906660e-27
#: Avogadro constant, 1/mol (CODATA 2018, exact).
N_AVOGADRO = 6.02214076e23

#: Molecular masses of the NRLMSIS species, in atomic mass units.
SPECIES_MASS_AMU = {
    "N2": 28.0134,
    "O2": 31.9988,
    "O": 15.9994,
    "He": 4.002602,
    "H": 1.00794,
    "Ar": 39.948,
    "N": 14.0067,
    "anomalous_O": 15.9994,
    "NO": 30.0061,
}

SECONDS_PER_DAY = 86400.0
SECONDS_PER_JULIAN_YEAR = 365.25 * SECONDS_PER_DAY
