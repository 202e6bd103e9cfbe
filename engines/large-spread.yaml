# Maxxforce 13 with a large cylinder-to-cylinder spread in breathing, EGR distribution and fuelling: every
# other fact as the default. A poorer EGR mixer and intake rail (about twice the stratification and jet
# maldistribution: runner EGR up to about +-15 % of the mean), ports with three times the flow-coefficient
# differences, a stronger exhaust-branch pulse imbalance, twice the coolant temperature rise along the
# block, and injectors at the edge of their delivery tolerance (+-4 %). Estimates at the upper end of the
# ranges in shared/reference/plant-physics-v2.md, not measurements of a real engine.
base: maxxforce13
name: large-spread

intake_mixing:
  near_amp: 0.08                # stratification along the rail (default 0.05)
  near_amp_max: 0.18            # (default 0.12)
  jet_amp: 0.10                 # EGR jet under/over-penetration (default 0.07)

cylinders:
  intake_cd_rel_offset: [0.06, -0.03, -0.09, 0.045, 0.0, 0.03]  # port flow differences (default x1/3)
  pulse_rel_gain: [1.35, 0.75, 1.0, 0.85, 1.30, 0.75]            # exhaust-branch pulse at the valve (default 0.9-1.15)
  coolant_offset_K: [-6.0, -4.0, -1.0, 1.0, 4.0, 6.0]            # coolant rise along the block (default +-3 K)
  fuel_rel_offset: [0.04, -0.03, 0.04, -0.04, 0.01, -0.02]       # delivery at its tolerance (default +-2.5 %)
