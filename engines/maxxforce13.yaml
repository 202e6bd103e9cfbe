# Navistar Maxxforce 13 plant configuration (emulator/plant). Units in key names or comments; SI otherwise.
# Unknown keys are rejected by load_engine_config(); every key is required.
name: maxxforce13

geometry:                       # paper Table 1 / Table 2
  bore_m: 0.126
  stroke_m: 0.166
  conrod_m: 0.251
  compression_ratio: 17.0
  n_cyl: 6
  ivc_cad: -148.5               # deg aTDC
  evo_cad: 137.0                # deg aTDC
  ivo_cad: -363.5               # deg aTDC firing (3.5 bTDC gas exchange), paper Table 1
  evc_cad: 389.0                # deg aTDC firing (29 aTDC gas exchange), paper Table 1
  firing_order: [1, 5, 3, 6, 2, 4]

airpath:                        # Wahlstrom & Eriksson (2011), 13 L parameter set (see README)
  c_pa: 1011.0
  c_va: 724.0
  R_a: 287.0
  gamma_a: 1.3964
  c_pe: 1332.0
  R_e: 286.0
  gamma_e: 1.2734
  gamma_cyl: 1.35
  T_amb: 298.46                 # K
  p_amb: 101111.0               # Pa
  V_im: 0.022                   # m3
  V_em: 0.020                   # m3
  V_d: 0.012419                 # m3, Maxxforce 13 displacement (W-E engine: 0.01274)
  q_HV: 4.29e+7                  # J/kg
  AFs: 14.57
  X_Oc: 0.2314
  c_vol: [-2.0817e-4, -3.4465e-3, 1.1497]
  eta_igch: 0.68936
  c_fric: [0.97272, -0.67688, 0.59819]
  eta_sc: 1.10153
  x_cv: 2.337e-14
  T_w: 298.46
  h_tot: 96.275
  d_pipe: 0.1
  l_pipe: 1.0
  n_pipe: 2.0
  R_c: 0.04
  c_wPsi: [1.0882e-8, -1.73198e-4, 1.028616]
  c_wPhi: [-1.42978e-8, -1.549881e-3, 29.64617]
  Q_c: [3.09190, -2.48232, -2.48232, 2.14786]   # row-major 2x2
  eta_cmax: 0.73636
  W_copt: 0.27534
  pi_copt: 1.04552
  c_pi: 0.27076
  R_t: 0.12                     # W-E 0.04; x3 in the BSR only: turbine matched to higher expansion ratios (see README)
  BSR_opt: 0.97552
  eta_tmmax: 0.60               # W-E 0.818; two-stage turbocharger's lower effective efficiency (see README)
  c_m: [1.35634, 2769.209, 0.0100001]
  w_tlin: 2796.90
  c_mlin: 1.40215
  A_vgtmax: 8.45577e-4
  K_t: 2.89019
  c_f1: 1.94796
  c_f2: -0.77631
  c_vgt1: 126.872
  c_vgt2: 117.145
  J_t: 2.0e-4
  A_egrmax: 4.0e-4
  Pi_egropt: 0.65
  c_egr: [-1.110424e-4, 0.01778061, 0.0]
  tau_degr: 0.065
  tau_egr1: 0.050
  tau_egr2: 0.13
  K_egr: 1.8
  tau_dvgt: 0.04
  tau_vgt: 0.025
  # --- emulator additions (documented scalings) ---
  egr_area_scale: 2.0           # x A_egrmax so 50 % EGR is reachable (reference notes: 1.5-2x)
  vgt_area_scale: 1.15          # x A_vgtmax: 1.5 bar reachable at 1500 rpm, phi 0.9, no EGR with the VGT open
  u_vgt_min_pct: 5.0            # VGT lower limit, % open (W-E: 20 %): 2.5 bar with 50 % EGR at phi 0.5
  w_t_init_rad_s: 5236.0        # turbo speed at start (W-E initial value, 50 krpm)
  substep_s: 0.005              # fixed explicit substep of the air path

charge_temp:                    # CAC core thermal mass + EGR cooler and manifold lags; coolant = static inverse + trim, lagged (see README)
  cac_gas_eff: 0.92             # estimate: gas-side effectiveness of a HD charge-air cooler core toward its core temperature (Kays & London NTU ~2.5)
  cac_core_J_per_K: 6000.0    # estimate: compact water-cooled CAC, ~5 kg aluminium core + ~0.4 kg coolant hold-up; core time constant ~2 s
  cac_coolant_W_per_K: 3000.0   # estimate: core-to-coolant UA of a water-cooled test-cell CAC; overall effectiveness 0.83-0.88 over the flow range
  egr_gas_eff: 0.95             # estimate: EGR cooler gas-side effectiveness toward its tube walls
  egr_core_J_per_K: 6000.0      # estimate: ~10 kg stainless tube bundle (500 J/kg K) + ~0.2 kg coolant; core tau ~1.5 s
  egr_coolant_W_per_K: 3600.0   # estimate: tube-to-coolant UA; overall effectiveness 0.85-0.93 over 0.05-0.25 kg/s EGR
  manifold_tau_s: 0.5           # estimate: manifold gas/wall thermal lag behind the mixed cooler outlets (gas residence 0.1-0.2 s + wall)
  coolant_K: 300.0              # nominal conditioned coolant temperature (initial value, centre of the trim range)
  coolant_tau_s: 1.0           # estimate: test-cell coolant conditioning valve + loop transport lag
  trim_kp: 2.0                  # coolant command: static inverse + 2 K/K proportional + integral trim on the T_im error
  trim_gain_per_s: 0.3          # integral trim (the static inverse carries the steady state; the PI speeds up transients)
  trim_limit_K: 60.0            # coolant command within 300 +- 60 K

intake_mixing:                  # EGR mixer -> well-mixed zone -> rail (plug flow) -> runners; maldistribution (see README)
  mixer_volume_m3: 0.004        # estimate: mixer + riser downstream of the EGR inlet (the W-E V_im 22 L also holds the CAC and ducts)
  rail_volume_m3: 0.006         # estimate: intake rail of a 12.4 L inline six (~0.5 x displacement)
  runner_volume_m3: 0.0004      # estimate: one intake runner + port, ~40 mm x 0.3 m
  runner_position: [1, 2, 3, 4, 5, 6]  # estimate: EGR enters at the front of the rail, cylinder 1 nearest
  near_amp: 0.05                # estimate: stratification along the rail, +-5 % relative at the reference flow (CFD studies: 5-15 %)
  near_ref_flow_m3_s: 0.10      # reference intake volume flow (~1200 rpm, 1.5 bar)
  near_flow_exp: 0.5            # estimate: dispersion ~ turbulence ~ Re^0.5: amplitude x (Q_ref / Q)^0.5
  near_amp_max: 0.12            # estimate: limit at idle flows
  jet_amp: 0.07                 # estimate: +-7 % relative from under- / over-penetration of the EGR jet
  jet_pattern: [0.6, -1.0, 1.0, -0.6, 0.4, -0.4]  # estimate: runners on the jet side (+) / far side (-), zero mean
  jet_J_opt: 6.0                # Holdeman (1993): single-side jets mix best at C = (S/H) sqrt(J) ~ 2.5, S/H ~ 1 -> J ~ 6
  jet_J_width: 1.0              # estimate: penetration effect saturates one e-fold of J away from the optimum
  air_duct_diameter_m: 0.09     # estimate: charge-air duct at the mixer
  egr_inlet_diameter_m: 0.045   # estimate: EGR inlet pipe at the mixer

sensors:                        # ECU sensor dynamics (plant-physics-v2.md sensors section; see README)
  map_tau_s: 0.003              # estimate: piezo-resistive MAP element + port, tau 1-5 ms
  map_ecu_filter_s: 0.010       # estimate: ECU first-order MAP filter ~10 ms
  maf_tau_s: 0.015              # estimate: hot-film MAF, tau 10-20 ms
  tim_tau_ref_s: 2.5            # estimate: 3 mm sheathed thermocouple / thermistor in the manifold, tau 1-5 s
  tim_ref_flow_kg_s: 0.25       # intake flow of the reference time constant (~1500 rpm, 2 bar)
  tim_flow_exp: 0.5             # forced convection on a cylinder (Hilpert/Whitaker Nu ~ Re^0.5): tau ~ (rho u)^-0.5
  tim_tau_min_s: 1.0            # limits: 1-5 s
  tim_tau_max_s: 5.0
  o2_im_t63_s: 0.15             # estimate: wideband (UEGO) cell response t63 0.1-0.2 s
  o2_im_transport_m3: 0.003     # estimate: rail to the sensor boss + protection-tube exchange: 20-45 ms at 0.14-0.07 m3/s
  o2_em_t63_s: 0.15             # estimate: wideband (UEGO) cell response t63 0.1-0.2 s
  o2_em_transport_m3: 0.010     # estimate: turbine + downpipe to the sensor (~8 L) + tube exchange: 15-40 ms
  pem_tau_s: 0.05               # estimate: exhaust-pressure sensor behind a cooling tube/snubber, with the ECU's
                                # filter against the blowdown pulses (20-100 ms); read as SPN 1209 (EI)

airpath_control:                # VGT / EGR-valve PI loops around the static W-E feedforward (see README)
  boost_kp: 1.0                 # decoupled PI: loops act on target offsets mapped by the inverse static Jacobian
  boost_ki_per_s: 5.0
  boost_int_limit_bar: 1.5     # |I| limit; only the start-up windup reaches it (was 1.0: it capped the Fig. 11 peak)
  boost_sched_pr: 1.5           # boost gains x (1.5 / (p_em/p_im))^8 where the steady state needs p_em/p_im > 1.5
  boost_sched_exp: 8.0
  egr_kp: 0.0
  egr_ki_per_s: 1.0
  egr_int_limit: 0.3
  pem_limit_ratio: 1.12         # exhaust-pressure limiter: p_em above 1.12 x its steady-state value stops VGT closing
  u_egr_max_pct: 80.0           # W-E f_egr peaks at 80.06 %: commands beyond add no area
  startup_boost_kp: 0.0         # start-up spool-up mode (switch-on until the boost first reaches its target): pure I ...
  startup_boost_ki_per_s: 7.0   # ... with a high gain: the loop winds up during the turbo run-up (paper Fig. 11 overshoot)
  ff_filter_s: 0.35             # targets + feedforward prefilter (at switch-on the ff leaves VGT open / EGR shut)
  vgt_ff_lag_s: 0.4             # VGT feedforward lags the EGR one (EGR valve dead time + lag, EGR filling)
  boost_lag_s: 1.0              # boost setpoint also through the expected turbo lag (2-DOF: little windup on steps)

valves:                         # estimates for a 4-valve HD diesel (plant-physics-v2.md: D_v 38-45 mm, lift 12-15 mm)
  intake_count: 2
  intake_diameter_m: 0.042      # estimate, inner seat diameter
  intake_max_lift_m: 0.0135     # estimate
  exhaust_count: 2
  exhaust_diameter_m: 0.039     # estimate
  exhaust_max_lift_m: 0.0130    # estimate
  lift_shape_exp: 1.5           # estimate: lift = L_max sin(pi x)^1.5 between the paper's open/close angles (smooth cam)
  cd_ld: [0.0, 0.05, 0.10, 0.15, 0.20, 0.25, 0.30, 0.40]              # L/D breakpoints
  cd_intake: [0.70, 0.69, 0.66, 0.62, 0.57, 0.52, 0.48, 0.40]        # estimate, curtain-area C_D falling with L/D (Heywood sec. 6.3)
  cd_exhaust: [0.72, 0.70, 0.67, 0.64, 0.60, 0.56, 0.52, 0.45]       # estimate, Heywood sec. 6.3 (exhaust valve shape)

gas_exchange:                   # crank-angle resolved EVO -> IVC, isentropic orifice flow (Heywood app. C)
  gamma: 1.35                   # estimate: one gamma for burned/fresh gas at 350-900 K (Heywood ch. 4)
  r_gas: 287.0                  # J/(kg K), as the combustion model
  coarse_cad: 12.0              # implicit step away from the valve events (quasi-steady strokes)
  overlap_cad: 3.0              # step over IVO-10..EVC+10 (overlap: sets the residual)
  event_cad: 4.0                # step over EVO..EVO+40 (blowdown) and IVC-20..IVC; 61 steps in all
  woschni_c1: 6.18              # Woschni (1967) gas-exchange coefficient
  exhaust_branch: [1, 1, 1, 2, 2, 2]   # split 3 + 3 manifold on a twin-entry turbine (estimate, common on HD 6-cyl)
  branch_volume_m3: 0.010       # estimate: half of the W-E V_em 0.020 m3
  blowdown_width_cad: 50.0      # estimate: blowdown mass-flow pulse width into the branch (choked phase after EVO)
  stale_cycles: 1.5             # an EVO state older than 1.5 cycles (no event for a while) is re-made by a warm-up cycle

walls:                          # lumped wall temperature per cylinder (plant-physics-v2.md: tau 20-60 s)
  coolant_K: 363.0              # estimate, 90 C coolant
  resistance_K_per_W: 0.0064    # estimate: steady T_w 450 K at Case 2 (wall heat 13.6 kW per cylinder at 1200 rpm)
  capacity_J_per_K: 6250.0      # estimate: tau = R C = 40 s
  initial_K: 450.0              # warm engine at start (test cell)

injection:                      # common rail (plant-physics-v2.md: 1200-2200 bar, 8 holes 0.15-0.20 mm)
  rail_pressure_bar: 1800.0     # estimate, at the reference fuel mass
  rail_ref_fuel_mg: 180.0       # rail-pressure map: p_rail = 1800 bar x (m_f / 180 mg)^1.2 (estimate: maps rise with load)
  rail_fuel_exp: 1.2
  rail_min_bar: 900.0
  rail_max_bar: 2500.0
  n_holes: 8                    # estimate
  hole_diameter_m: 0.00019      # estimate
  nozzle_cd: 0.72               # estimate (nozzle discharge coefficient)
  fuel_density_kg_m3: 832.0     # diesel

combustion:
  grid_cad: 1.0
  gamma_motored: 1.36           # piecewise-constant gamma: unburned charge ...
  gamma_burned: 1.28            # ... and burning/burned gas after gamma_switch_cad (Heywood ch. 4: 1.25-1.3)
  gamma_switch_cad: -5.0
  woschni_c1: 2.28              # Woschni (1967), compression/combustion
  woschni_c2: 3.24e-3           # Woschni (1967), combustion term
  woschni_z_max: 3.0            # estimate: combustion term <= 2x the motored gas velocity (explicit pass: bounded loss at low speed)
  tau_A_ms: 2.4                 # Assanis et al. (2003) ignition delay, tau = A phi^-0.2 p^-1.02 exp(Ea/T) (X_O2/o2_ref)^-k
  tau_Ea_K: 2100.0
  tau_p_exp: 1.02
  tau_phi_exp: 0.2
  tau_o2_exp: 1.0               # estimate: dilution (lower O2) lengthens the delay, tau ~ X_O2^-1
  burn_grid_cad: 1.0            # burn grid starts at the actual SOI (heat release smooth in SOI)
  c_mod_per_ms: 0.45            # Chmela & Orthaber (1999) C_mod, tuned: CA50 = 8 CAD with SOI -10..-2.5 at the paper points
  c_rate_s: 0.0034              # Chmela & Orthaber (1999) C_rate: exp(C_rate sqrt(k)/V^(1/3)) ~ 7 at TDC during injection
  c_turb: 0.2                   # estimate (Chmela & Orthaber: C_turb)
  c_diss_per_ms: 0.5            # estimate (Chmela & Orthaber: C_diss), turbulence decay after the injection
  mix_air_ratio: 20.0           # estimate lambda_diff L_st = 1.4 x 14.5 (Chmela & Orthaber)
  lst_o2_exp: 0.5               # estimate: L_st of diluted gas ~ (0.232/x_O2)^0.5 (more gas to entrain per fuel; 1 = full stoichiometric need)
  o2_ref: 0.232                 # fresh-air O2 mass fraction: the reference of the delay, the mixing rate and L_st
  o2_rate_exp: 1.0              # rate x x_O2/x_O2,ref (plus L_st ~ 1/x_O2 in k: more gas to entrain per fuel)
  p_ref_pa: 2.1e+5              # reference IVC pressure (2 bar boost)
  p_exp: 1.3                    # estimate, tuned: rate x (p_IVC/p_ref)^1.3: spray entrainment grows with charge density (~ sqrt(rho_a), Naber & Siebers 1996) plus denser-charge mixing; on pressure, so the charge temperature acts only through the delay
  premix_prep_frac: 0.4         # estimate: pool prepared during the delay at 0.4 x the mixing rate (b <= 1 keeps CA50 monotonic in SOC)
  premix_dur_cad: 6.0           # estimate: premixed burn 4-8 CAD (plant-physics-v2.md)
  premix_wiebe_m: 1.0           # estimate
  comb_eff: 0.98
  lhv_J_per_kg: 4.29e+7

cylinders:                      # spread, cylinder 1..6 (estimates, sum ~0; reference notes: EGR +-5-15 %, fuel +-2-3 %)
  fuel_rel_offset: [0.02, -0.015, 0.025, -0.02, 0.0, -0.01]     # injector delivery drift
  soi_offset_cad: [0.3, -0.2, 0.1, -0.4, 0.2, 0.0]              # injector hydraulic delay drift, CAD (tenths)
  intake_cd_rel_offset: [0.02, -0.01, -0.03, 0.015, 0.0, 0.01]  # port/runner flow differences
  pulse_rel_gain: [1.15, 0.90, 1.00, 0.95, 1.10, 0.90]          # branch pulse at the valve (runner length/junction)
  coolant_offset_K: [-3.0, -2.0, -0.5, 0.5, 2.0, 3.0]           # estimate: coolant warms front to rear along the block (5-8 K on inline sixes)

envelope:                       # the operating envelope the model is sized for: targets and SOI outside it are refused
  speed_rpm: [500.0, 2100.0]    # up to the rated speed of the class (2100 rpm)
  charge_temp_K: [280.0, 360.0]
  boost_bar: [1.0, 3.2]         # absolute intake manifold pressure
  phi: [0.2, 1.0]
  egr: [0.0, 0.6]
  soi_cad: [-30.0, 10.0]        # CAD aTDC
