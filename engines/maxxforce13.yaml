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

gas_exchange:
  p_loss_at_1500rpm: 0.030      # P_IVC/p_im - 1 loss at 1500 rpm, scales with (N/1500)^2
  ram_gain_at_1500rpm: 0.012    # inertial ram recovery at 1500 rpm, scales with N/1500
  wall_heating_K: 14.0          # charge heating by ports/walls
  xr_scale: 2.23                # x the W-E residual fraction (W-E x_r ~0.03 with the W-E p_em vs paper mean 0.064)
  xr_egr_exp: 0.83              # x exp(-k EGR): calibrated to the paper's Case 4 (0.0721 at 0 % -> 0.0415 at 50 %)
  xr_speed_exp: -0.5            # x (N/1200)^k
  residual_cool_frac: 0.25      # residual gas cools this fraction of (T_e - T_wall) before mixing

combustion:
  grid_cad: 1.0
  T_wall_K: 450.0
  gamma_motored: 1.36           # piecewise-constant gamma: unburned charge ...
  gamma_burned: 1.30            # ... and burning/burned gas after gamma_switch_cad
  gamma_switch_cad: -5.0
  woschni_c1: 2.28
  woschni_c2: 3.24e-3
  tau_A_ms: 2.4                 # Assanis et al. (2003) ignition delay, tau = A phi^-0.2 p^-1.02 exp(Ea/T) (X_O2/0.232)^-k
  tau_Ea_K: 2100.0
  tau_p_exp: 1.02
  tau_phi_exp: 0.2
  tau_o2_exp: 0.8
  premix_frac_max: 0.35         # premixed fraction, grows with the ignition delay
  premix_frac_delay_gain: 0.08  # per CAD of ignition delay
  premix_dur_cad: 8.0
  premix_m: 2.0
  diff_dur_cad: 36.0
  diff_m: 0.9
  dur_dilution_exp: 0.6         # durations x (1 + X_d)^k, X_d = EGR + x_r (in-cylinder burned gas)
  dur_phi_exp: 0.3              # x (phi/0.7)^k
  dur_speed_exp: 0.5            # x (N/1200)^k (in CAD: faster engine, more CAD)
  dur_boost_exp: -0.2           # x (p_ivc/2 bar)^k (density/turbulence)
  wiebe_a: 6.908
  comb_eff: 0.98
  lhv_J_per_kg: 4.29e+7

cylinders:                      # spread, cylinder 1..6 (sum ~0); EGR +-5-15 % of mean, T_IVC +-5-10 K, fuel +-2-3 %
  egr_rel_offset: [0.08, -0.06, 0.12, -0.10, 0.03, -0.07]
  t_ivc_offset_K: [-4.0, 6.0, -7.0, 8.0, 2.0, -5.0]
  fuel_rel_offset: [0.02, -0.015, 0.025, -0.02, 0.0, -0.01]
  p_ivc_rel_offset: [0.005, -0.003, 0.008, -0.006, 0.001, -0.005]

truth_states:                   # paper Table 5: alpha = N phi^-c12 (Eq. 17), beta = phi^c17 (Eq. 18)
  c12: 0.0756
  c17: 0.628
