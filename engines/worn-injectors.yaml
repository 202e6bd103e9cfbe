# Maxxforce 13 with worn, partly coked injectors (a high-mileage engine): every other fact as the default.
# What a controls engineer would meet after ~500,000 km: the hydraulic opening delay has drifted by up to
# a CAD from cylinder to cylinder, delivery drifts by +-4-6 %, and coking has cut the nozzle flow by ~10 %
# (longer injections at the same fuel mass). Values are estimates, sized from the ranges in
# shared/reference/plant-physics-v2.md (timing drift of tenths of a CAD when new; delivery +-2-3 % when
# new) roughly doubled to tripled for wear; not measurements of a real engine.
base: maxxforce13
name: worn-injectors

injection:
  nozzle_cd: 0.65               # coked nozzles: -10 % flow at the same rail pressure (default 0.72)

cylinders:
  soi_offset_cad: [0.9, -0.5, 0.6, -0.9, 0.7, -0.3]            # hydraulic delay drift, CAD (default +-0.4)
  fuel_rel_offset: [0.05, -0.04, 0.06, -0.05, 0.02, -0.03]     # delivery drift (default +-2.5 %)
