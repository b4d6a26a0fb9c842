# SWIFT parameters for preset 'two-arms' (with --set overrides) (20000 particles), written by:
#   /work/runs/bin/vplanet ics --preset two-arms --particles 20000 --for swift --out swift-n20000 --snapshot-every 0.1
# Units: G = 1 with 1 length unit = 3.085677581e18 cm and 1 mass unit = 1.98892e33 g
# (velocity unit sqrt(G M / L) = 6.558979095098855e3 cm/s, time unit 4.7045089430239956e14 s). See README.txt.

InternalUnitSystem:
  UnitMass_in_cgs:     1.98892e33
  UnitLength_in_cgs:   3.085677581e18
  UnitVelocity_in_cgs: 6.558979095098855e3
  UnitCurrent_in_cgs:  1
  UnitTemp_in_cgs:     1

PhysicalConstants:
  G: 1.0   # exactly the G of vplanet's code units

TimeIntegration:
  time_begin: 0.
  time_end:   8
  dt_min:     1e-10
  dt_max:     0.01

Snapshots:
  basename:   snap
  subdir:     output
  time_first: 0.
  delta_time: 0.1

Statistics:
  delta_time: 0.01

SPH:
  resolution_eta: 1.2348   # 48 neighbours (cubic spline)
  CFL_condition:  0.1

EoS:   # isothermal p = T rho with T = 0.1: u = T / (gamma - 1), gamma = 5/3
  isothermal_internal_energy: 0.15

Gravity:
  eta:          0.025
  MAC:          adaptive
  theta_cr:     0.7
  epsilon_fmm:  0.001
  # Softening: one vplanet grid cell, h = 0.025
  comoving_DM_softening:         0.025
  max_physical_DM_softening:     0.025
  comoving_baryon_softening:     0.025
  max_physical_baryon_softening: 0.025

InitialConditions:
  file_name: ./ics.hdf5
  periodic:  0
