# Pressure-to-medium detection: hysteresis band in metres of water, debounce and filter.
# Generated from amphibious_planner/core/parameters.py: python -m amphibious_planner.core.parameters --write config
/**:
  ros__parameters:
    # Pressure at the water surface, Pa: depth = (p - atmospheric_pressure) / (rho g). [50000 .. 150000]
    atmospheric_pressure: 101325.0
    # Water density, kg/m^3. [900 .. 1100]
    water_density: 1000.0
    # Depth above which the medium is water, m. [0 .. 10]
    enter_water_depth: 0.2
    # Depth below which the medium is land again (hysteresis), m. [0 .. 10]
    exit_water_depth: 0.05
    # A new medium must hold this long before it is reported, s. [0 .. 60]
    debounce_s: 0.5
    # Time constant of the depth low-pass filter, s. [0 .. 60]
    filter_tau_s: 0.2
    # Running median over this many readings before the low-pass: removes isolated spikes (1 = off). The first decision, and the first after a jump back of the clock, waits until this many readings have come. [1 .. 101]
    median_window: 5
    # No pressure reading for this long raises a WARN (the medium is kept), s. [0.05 .. 60]
    stale_timeout: 1.0
    # Diagnostics publishing rate, Hz. [0.1 .. 50] (read only: set at start-up)
    diagnostics_rate: 1.0
