# Every figure each `tendon experiment` writes, with its target and where the target comes from.
# The experiment code names a row by `key` and passes the measured value; it holds no target of its
# own (src/targets.rs reads this file, compiled in; the format is documented there).
#
#   figure     the name in results.json; {arg} / {arg:.N} are filled by the run
#   kind       at_least | at_most | between | within | within_rel | above | below (strict) | flag (yes/no) | reported
#   target     a number, [lo, hi] (between), or "{arg}": a value the run computes (e.g. a model prediction)
#   tolerance  within: absolute; within_rel: a fraction of the target
#   describe   the target text in results.json when it is not the standard one
#   source     the paper's table / figure / equation ("seed NNN ..."), or "ours: <reason>"
#   paper      the paper's own value of the figure, where it states one (or one per value of `paper_by`)
#
# `reported` figures have no criterion: they are shown beside the paper where it gives a number.
# tests: `cargo test -p tendon-experiments` checks every row parses, has a valid source, and that each
# experiment's rows are exactly the figures its code writes.

# ---------------------------------------------------------------------------------------------------
# Seed 003: the Bowden-cable SEA (issue 5)

sea_identification:
  - key: omega_e_fit
    figure: "ω_e fitted, {spring}-compliance spring vs sqrt(c_tot/M) = {omega_model:.1} rad/s"
    unit: rad/s
    kind: within_rel
    target: "{omega_model}"
    tolerance: 0.10
    source: "seed 003 §6 / Table 2: the fitted ω_e agree with the model's sqrt(c_tot/M) within 10 %"
    paper: {high: 41, medium: 55, low: 66}
    paper_by: spring
  - key: vaf_fit
    figure: "VAF of the 2nd-order fit (eq. 5), {spring}-compliance spring"
    unit: "%"
    kind: at_least
    target: 70
    source: "seed 003 Table 3: overall VAF of the 2nd-order fit 77/86/71 %, worst single run 70 %"
    paper: {high: 77, medium: 86, low: 71}
    paper_by: spring
  - key: coherence
    figure: "min coherence over 0.1-20 Hz, {spring}-compliance spring"
    kind: at_least
    target: 0.9
    source: "ours: an FRF line with coherence below 0.9 is not a measurement (seed 003 §4.3 checks coherence, gives no number)"
  - key: zeta_fit
    figure: "ζ fitted, {spring}-compliance spring (Table 2: 0.67/0.47/0.40)"
    kind: reported
    source: "seed 003 Table 2; reported: this run has no cable friction (ideal plant), so ζ is the model's viscous d alone"
    paper: {high: 0.67, medium: 0.47, low: 0.40}
    paper_by: spring
  - key: gain_fit
    figure: "K_H fitted, {spring}-compliance spring"
    unit: N/V
    kind: reported
    source: "seed 003 Table 2 gives K̂_H 4.3/5.4/5.4 for its own command scaling; ours is N/V of the simulated motor, not comparable"
  - key: omega_e_rises_with_stiffness
    figure: "ω_e rises with spring stiffness (high < medium < low compliance, Table 2 trend)"
    kind: flag
    source: "seed 003 Table 2: ω̂_e 41 < 55 < 66 rad/s from the high- to the low-compliance spring"
  - key: zeta_stick
    figure: "ζ fitted with stick friction, medium spring, RMS u {rms} V, 0.1-30 Hz (Table 3: 0.49 at 1.0, 0.36 at 2.0)"
    kind: reported
    source: "seed 003 Table 3 (medium spring); reported: the simulated stick friction gives a higher ζ (issue 15 compares it)"
    paper: {"1": 0.49, "2": 0.36}
    paper_by: rms
  - key: omega_e_stick
    figure: "ω_e fitted with stick friction, medium spring, RMS u {rms} V"
    unit: rad/s
    kind: reported
    source: "seed 003 Table 3 (medium spring): ω̂_e 51 rad/s at RMS u 1.0 V, 55 at 2.0 V"
    paper: {"1": 51, "2": 55}
    paper_by: rms
  - key: vaf_stick
    figure: "VAF with stick friction, RMS u {rms} V"
    unit: "%"
    kind: reported
    source: "seed 003 Table 3 (medium spring): VAF 86 % at RMS u 1.0 V, 91 % at 2.0 V; the simulated bench has no noise (issue 15)"
    paper: {"1": 86, "2": 91}
    paper_by: rms
  - key: zeta_ratio_stick
    figure: "ζ(RMS u 1.0 V) / ζ(RMS u 2.0 V) with stick friction (> 1: damping rises at small amplitude)"
    kind: at_least
    target: 1.05
    source: "seed 003 §5.1 / Table 3: the damping ratio rises at small command amplitude (0.49/0.36 = 1.36); 1.05 asks for the direction"
    paper: 1.36
  - &timeouts
    key: timeouts
    figure: "lockstep command timeouts over all stack runs"
    kind: at_most
    target: 0
    source: "ours: a lockstep timeout replaces a command by the safe command, so the run is not the one intended"

sea_force_bandwidth:
  - key: bandwidth_small_90
    figure: "−3 dB bandwidth, small force (RMS {rms} N ≈ {torque:.2} N m), 90° course{crossing}"
    unit: Hz
    kind: at_least
    target: 20
    source: "seed 003 §5.2.2 / abstract: force bandwidth over 20 Hz for the smaller forces, standard 90° cable course"
    paper: 20
  - key: bandwidth_small_180
    figure: "−3 dB bandwidth, small force, 180° course{crossing}"
    unit: Hz
    kind: reported
    describe: "reported (must be below the 90° one)"
    source: "seed 003 §6: with excessive bending the small-torque bandwidth fell to 2-3 Hz; bandwidth_ratio_180_90 checks the direction"
  - key: peak_ratio_180
    figure: "180° course: peak |F_a| / peak |F_ref| (stable: bounded)"
    kind: at_most
    target: 2.0
    source: "ours: the loop must stay stable on the 180° course (seed 003 §6 warns of instability once gains are raised there)"
  - key: bandwidth_ratio_180_90
    figure: "bandwidth 180° / bandwidth 90° (< 1: excessive bending lowers the bandwidth)"
    kind: at_most
    target: 0.95
    source: "seed 003 §6: excessive cable bending lowers the small-force bandwidth"
  - key: bandwidth_large
    figure: "large-force (500 N ≈ 23.5 N m) −3 dB bandwidth vs saturation limit f_e·sqrt(1 + F_m,max/F) = {f_sat:.2} Hz"
    unit: Hz
    kind: within_rel
    target: "{f_sat}"
    tolerance: 0.15
    source: "seed 003 §4.2 (after Robinson 2000): the large-force bandwidth is set by saturation; ours: its value for the simulated 600 N motor limit, ±15 %"
    paper: 11
  - key: bandwidth_large_over_f_e
    figure: "large-force bandwidth / (sqrt(c_tot/M)/2π = {f_e:.2} Hz) (paper: 11 Hz / 8.75 Hz = 1.26)"
    kind: between
    target: [1.0, 2.0]
    source: "seed 003 §5.2.2: 11 Hz large-force bandwidth against f_e = 8.75 Hz (ratio 1.26); [1, 2] allows for the simulated motor limit"
    paper: 1.26
  - key: saturated_fraction_large
    figure: "large force: fraction of ticks with the command saturated (saturation is what limits it)"
    kind: at_least
    target: 0.05
    source: "ours: the large-force run must saturate, or it does not test the saturation limit"
  - key: bandwidth_large_over_small
    figure: "large-force bandwidth below the small-force one"
    kind: at_most
    target: 0.9
    source: "seed 003 §7: the minimal bandwidth appears at higher forces, caused by saturation"
  - *timeouts

sea_output_impedance:
  - key: impedance_reduction_min
    figure: "stack: min impedance reduction zero-force vs uncontrolled over 0.7-4 Hz ({lines} multisine lines; at {at_hz:.1} Hz)"
    unit: dB
    kind: at_least
    target: 10
    source: "seed 003 §5.2.3: 10-13 dB impedance reduction over the 0.7-4 Hz band of hand perturbations"
    paper: 10
  - key: impedance_reduction_max
    figure: "stack: max impedance reduction over 0.7-4 Hz (paper: 10-13 dB)"
    unit: dB
    kind: reported
    source: "seed 003 §5.2.3: the top of the 10-13 dB range"
    paper: 13
  - key: impedance_1hz
    figure: "stack: |Z| {mode} at 1 Hz"
    unit: N/m
    kind: reported
    source: "seed 003 Fig. 16 plots |Z| controlled and uncontrolled but states no value"
  - key: impedance_4hz
    figure: "stack: |Z| {mode} at 4 Hz"
    unit: N/m
    kind: reported
    source: "seed 003 Fig. 16 plots |Z| controlled and uncontrolled but states no value"
  - key: reduction_4hz_vs_library
    figure: "stack 4 Hz reduction − library harness (sea_control::impedance, 4 Hz sine: {library_db:.2} dB)"
    unit: dB
    kind: between
    target: [-1.0, 1.0]
    source: "ours: the stack and the in-process harness run the same law and plant; 1 dB covers multisine vs single-sine excitation"
  - key: impedance_reduction_stick_min
    figure: "stack, stick friction on (90°): min impedance reduction over 0.7-4 Hz"
    unit: dB
    kind: reported
    source: "seed 003 §5.2.3 measured with the real cable's stick; ours is a describing function of the stick model at 5 mm, shown beside the linear check"
  - key: impedance_reduction_stick_max
    figure: "stack, stick friction on (90°): max impedance reduction over 0.7-4 Hz"
    unit: dB
    kind: reported
    source: "seed 003 §5.2.3 measured with the real cable's stick; ours is a describing function of the stick model at 5 mm, shown beside the linear check"
  - key: impedance_coherence
    figure: "stack: min coherence x3 -> F_a over the band, both runs"
    kind: at_least
    target: 0.9
    source: "ours: an FRF line with coherence below 0.9 is not a measurement"
  - key: stick_peak_percent
    figure: "stack: peak |torque| under 4 Hz imposed motion, zero-force, stick on (90°), % of 30 N m"
    unit: "%"
    kind: at_most
    target: 2.5
    source: "seed 003 abstract / §7: torque peaks under 4 Hz imposed motion below 2.5 % of the 30 N m actuator (0.7 N m = 2.3 %)"
    paper: 2.33
  - key: stick_peak_torque
    figure: "stack: that peak torque (paper: ≈ 0.7 N m)"
    unit: N m
    kind: reported
    source: "seed 003 §5.2.3: maxima of about 0.7 N m for 4 Hz imposed motion; the % row above holds it"
    paper: 0.7
  - key: stick_peak_torque_uncontrolled
    figure: "stack: peak torque uncontrolled under the same motion"
    unit: N m
    kind: reported
    source: "seed 003 Fig. 17 shows the uncontrolled torque but states no value"
  - *timeouts

sea_fidelity:
  - key: fidelity_closed_2hz
    figure: "fidelity (eq. 6) closed loop at 2 Hz, 2 N m, low-compliance spring, stick on (90°)"
    unit: "%"
    kind: at_least
    target: 95
    source: "seed 003 §7: fidelity of the force control above 95 %; Fig. 18: 98.7 % at 2 Hz (low-compliance spring)"
    paper: 98.7
  - key: fidelity_closed
    figure: "fidelity closed loop at {f_hz} Hz"
    unit: "%"
    kind: reported
    source: "seed 003 Figs. 18-19: 98.7 % at 2 Hz, 94.7 % at 20 Hz (other frequencies only as the plot of Fig. 20); the ideal simulated bench does not fall with frequency (issue 15)"
    paper: {"2": 98.7, "20": 94.7}
    paper_by: f_hz
  - key: fidelity_uncontrolled
    figure: "fidelity uncontrolled at {f_hz} Hz (output {torque:.2} N m peak)"
    unit: "%"
    kind: reported
    source: "seed 003 Fig. 20 plots the uncontrolled fidelity but states no value"
  - key: controller_improves_fidelity
    figure: "controller improves fidelity below 15 Hz (closed >= uncontrolled at 1, 2, 5, 10 Hz)"
    kind: flag
    source: "seed 003 §6: below 15 Hz the feedback controller improves the fidelity"
  - *timeouts

sea_spring_tradeoff:
  - key: ultimate_gain
    figure: "library (ultimate cycle, 1 kHz ZOH P loop): max stable force gain K_u, {spring}-compliance spring"
    unit: V/N
    kind: reported
    source: "seed 003 §7: a stiff spring reduces the maximum allowable controller gain; no value is given"
  - key: gain_margin
    figure: "library: gain margin of K_p = {kp:.3} V/N on the {spring}-compliance spring"
    unit: dB
    kind: at_least
    target: 0
    source: "ours: the default force gain (Ziegler-Nichols on the medium spring) must be stable on every spring, so the trade-off runs at stable gains"
  - key: stiffest_lowest_gain
    figure: "stiffest spring allows the lowest stable gain (K_u low < medium < high compliance)"
    kind: flag
    source: "seed 003 §7: a stiff spring reduces the maximum allowable controller gain"
  - key: p_loop_medium_settles
    figure: "stack: P gain {kp:.3} V/N, medium spring settles (RMS oscillation 1.5-2 s)"
    unit: N
    kind: at_most
    target: 1.0
    source: "ours: a gain between K_u(low) and K_u(medium) must settle on the medium spring: the K_u ordering seen through the stack"
  - key: p_loop_low_oscillates
    figure: "stack: P gain {kp:.3} V/N, low-compliance (stiffest) spring oscillates (RMS oscillation 1.5-2 s)"
    unit: N
    kind: at_least
    target: 10
    source: "ours: the same gain must oscillate on the stiffest spring (above its K_u): the other half of the ordering"
  - key: saturation_onset
    figure: "stack: lowest frequency with > 1 % saturated ticks at 400 N, {spring}-compliance spring{note}"
    unit: Hz
    kind: reported
    source: "seed 003 §7: a compliant spring saturates first as displacements grow; no frequencies are given"
  - key: softest_saturates_first
    figure: "softest spring saturates first (lowest saturation frequency: high-compliance)"
    kind: flag
    source: "seed 003 §7: a low spring stiffness decreases the bandwidth because demanded displacements, velocities and accelerations saturate"
  - *timeouts

# ---------------------------------------------------------------------------------------------------
# Seed 004: the variable-stiffness virtual leg (issue 5)

virtual_leg_tracking:
  - key: max_error_low_k
    figure: "{law}: max |K_meas − K_des|/K_des for K_des ≤ 10 kN/m"
    unit: "%"
    kind: at_most
    target: 10
    source: "seed 004 §4.1 / §5: both laws track with small, tolerable deviations below 10-13 kN/m (Fig. 12); ours: 10 % as 'tolerable'"
  - key: mean_error_high_k
    figure: "{law}: mean |error| for K_des in 15-20 kN/m"
    unit: "%"
    kind: reported
    source: "seed 004 Fig. 12: errors grow above 15 kN/m, less for TBA; values only as a plot"
  - key: max_error_high_k
    figure: "{law}: max |error| for K_des in 15-20 kN/m"
    unit: "%"
    kind: reported
    source: "seed 004 Fig. 12: errors grow above 15 kN/m, less for TBA; values only as a plot"
  - key: tba_over_sfa_error
    figure: "mean |error| 15-20 kN/m: TBA / SFA (< 1: TBA more accurate, as the paper found)"
    kind: at_most
    target: 1.0
    source: "seed 004 §4.1: TBA tracks more accurately than SFA in 14-20 kN/m"
  - *timeouts

virtual_leg_landing:
  - key: peak_grf
    figure: "peak GRF, {label}"
    unit: N
    kind: reported
    source: "seed 004 Fig. 14 plots the GRF with and without stiffness control but states no value"
  - key: max_grf_rate
    figure: "max dGRF/dt, {label}"
    unit: N/s
    kind: reported
    source: "seed 004 Fig. 14 plots the GRF with and without stiffness control but states no value"
  - key: ticks_without_scheduler
    figure: "ticks without a scheduler answer (/leg/scheduled_stiffness stamped t_k)"
    kind: at_most
    target: 0
    source: "ours: in the chained lockstep graph every tick waits for the scheduler's K; a missing answer is a broken chain"
  - key: k_command_vs_scheduler
    figure: "max |K in /leg/command − scheduler's K| over all ticks (leg controller uses the scheduler's value)"
    unit: N/m
    kind: at_most
    target: 1.0e-9
    source: "ours: the leg controller must apply exactly the scheduler's K (it is passed on, not recomputed)"
  - key: ramp_start_after_touchdown
    figure: "ramp start − touchdown (first GRF ≥ 30 N), s (contact-triggered: within 2 ticks)"
    unit: s
    kind: between
    target: [0.0, 0.0021]
    source: "seed 004 §4.2: the stiffness is 10 kN/m when the leg lands and then rises; ours: the ramp is triggered by contact, within 2 ticks of 1 ms"
  - key: k_at_touchdown
    figure: "K at touchdown"
    unit: N/m
    kind: within_rel
    target: 10000
    tolerance: 1.0e-6
    source: "seed 004 §4.2: the desired stiffness at landing is 10 kN/m"
    paper: 10000
  - key: k_stance
    figure: "stance stiffness reached after the ramp"
    unit: N/m
    kind: within_rel
    target: 20000
    tolerance: 1.0e-6
    source: "seed 004 §4.2 / Fig. 13: the stiffness rises from 10 to 20 kN/m during landing"
    paper: 20000
  - key: peak_grf_ratio
    figure: "peak GRF: variable stiffness / position control (< 1)"
    kind: at_most
    target: 0.95
    source: "seed 004 §4.2: the GRF with stiffness control is smaller and smoother than without (Fig. 14); 0.95 asks for a clear reduction"
  - key: grf_rate_ratio
    figure: "max dGRF/dt: variable stiffness / position control (< 1)"
    kind: at_most
    target: 0.95
    source: "seed 004 §4.2: without stiffness control the GRF fluctuates larger and sharper (Fig. 14)"
  - key: grf_chain_vs_in_node
    figure: "max |GRF(scheduler chain) − GRF(profile inside virtual_leg_node)| over all ticks"
    unit: N
    kind: at_most
    target: 1.0e-6
    source: "ours: the scheduler chain must add no delay: the same landing with the profile inside the node gives the same force"
  - *timeouts

# ---------------------------------------------------------------------------------------------------
# Seeds 000/001: the AMASC (issue 4)

amasc_static_fit:
  - key: error_three_term
    figure: "mean |error| 3-term fit (hysteresis, noise 0.5 N)"
    unit: N
    kind: at_least
    target: "{error_14_term}"
    source: "seed 001 §4.1 / Fig. 12(a-b): the 14-term polynomial fits with lower error than the 3-term one"
  - key: error_14_term
    figure: "mean |error| 14-term fit"
    unit: N
    kind: at_least
    target: "{error_pulley}"
    source: "seed 001 §4.1 / Fig. 12(c): the eq. (11) pulley fit is more accurate than any polynomial fit"
  - key: seeds_ordered
    figure: "seeds with Fig. 12(d) ordering pulley < 14-term < 3-term"
    kind: at_least
    target: "{seeds}"
    source: "seed 001 Fig. 12: the ordering pulley < 14-term < 3-term; ours: it must hold for every noise seed, not on average"
  - key: a1_recovered
    figure: "a1 recovered by the eq. (11) fit (no hysteresis)"
    unit: N/m
    kind: within_rel
    target: 3000
    tolerance: 0.02
    source: "ours: the simulated load cell's spring is linear with a1 = 3000 N/m (bench springs); eq. (11) must recover it within 2 % under 0.5 N noise"

amasc_step:
  - key: motor_target_equals_setpoint
    figure: "max |x1* - x2*| over the run (K* = K_eff)"
    unit: m
    kind: at_most
    target: 1.0e-9
    source: "seed 001 eq. (7): with K* = K_eff and b* = b2 the motor target is x1* = x2* exactly"
  - key: tuned_every_tick
    figure: "law status tuned at every tick"
    kind: flag
    source: "seed 001 eqs. (6-9): K* = K_eff is the tuned case; the law must report it on every tick"
  - key: motor_final_error
    figure: "motor position error at the end |x1 - x2*|"
    unit: m
    kind: at_most
    target: 1.0e-4
    source: "ours: 2 s after the step the motor servo has settled to 0.1 mm (1 % of the 10 mm step)"
  - key: motor_rise_time
    figure: "motor 90% rise time"
    unit: s
    kind: at_most
    target: 0.15
    source: "ours: the motor servo reaches 90 % of the 10 mm step within 0.15 s (seed 001 Fig. 13(a) shows the step response but states no rise time)"
  - key: leg_final_error
    figure: "leg position error at the end |x2 - x2*|"
    unit: m
    kind: at_most
    target: "{tenth_of_step}"
    source: "seed 001 §4.2: the leg follows through the lightly damped springs and still oscillates (Fig. 13(a)); ours: within 10 % of the step"

amasc_bode:
  - key: natural_frequency
    figure: "x3 = {x3} m: natural frequency vs sqrt(K_eff/M2)"
    unit: Hz
    kind: within_rel
    target: "{f_pred}"
    tolerance: 0.05
    source: "seed 001 Fig. 13(b): the leg/motor resonance moves with the pretension as sqrt(K_eff/M2) (M2 = J2/r2² of Table 3)"

amasc_impedance_ratio:
  - key: tuned_magnitude_error
    figure: "tuned: worst |Z/Z*| - 1 over 0.5-50 Hz"
    kind: at_most
    target: 0.03
    source: "seed 001 §4.2 / Fig. 14, seed 000 Fig. 10: tuned, the AMASC has no bandwidth limit (|Z/Z*| = 1 at all frequencies)"
    paper: 0
  - key: tuned_phase_error
    figure: "tuned: worst |phase| over 0.5-50 Hz"
    unit: deg
    kind: at_most
    target: 3.0
    source: "seed 001 Fig. 14, seed 000 Fig. 10: tuned, the phase of Z/Z* stays at 0"
    paper: 0
  - key: frequency_points
    figure: "frequency points (log-spaced 0.5-50 Hz)"
    kind: at_least
    target: 12
    source: "ours: the 12-point stepped sine must have produced every point (a lost segment would pass the other rows)"
  - key: mistuned_low_frequency
    figure: "K* = {factor} K_eff: |Z/Z*| at 0.5 Hz"
    kind: within
    target: 1.0
    tolerance: 0.05
    source: "seed 001 §4.2 / Fig. 14: mistuned, the set-point law still emulates K* at low frequency"
    paper: 1
  - key: mistuned_high_frequency
    figure: "K* = {factor} K_eff: |Z/Z*| at 50 Hz (tends to K_eff/K*)"
    kind: within_rel
    target: "{k_eff_over_k_star}"
    tolerance: 0.10
    source: "seed 001 Fig. 14: mistuned, the system cannot keep up at high frequency and shows its physical K_eff"

amasc_stiffness_tracking:
  - key: inversion_error
    figure: "{inversion} inversion: worst |K_eff/K* - 1| after settling"
    kind: at_most
    target: 0.05
    source: "seed 001 §3: the pretension x3 is set from K* by inverting the 3-term fit (closed form) or eq. (11) (numerically); ours: within 5 %, the 3-term fit's accuracy"
  - key: rclpy_inversion_error
    figure: "rclpy steps, closed-form inversion: worst |K_eff/K* - 1| after settling"
    kind: at_most
    target: 0.05
    source: "ours: the same steps sent live from rclpy must give the same accuracy as the scheduled ones"
  - key: emulated_impedance
    figure: "K* = {k} N/m (out of range): |Z/K*| at {f} Hz"
    kind: within
    target: 1.0
    tolerance: 0.05
    source: "seed 001 §3 eq. (7): beyond the mechanical range the set-point law emulates K* at low frequency"
  - key: emulating
    figure: "K* = {k} N/m: set-point law reports emulating"
    kind: flag
    source: "ours: an out-of-range K* must be reported as emulated, not silently clamped"

amasc_motor_work:
  - key: work_tuned_over_stiff
    figure: "tuned gross motor work / K* = 2 K_eff gross work"
    kind: at_most
    target: 0.02
    source: "seed 000 §III-B: in the ideal (tuned) setting the motor does very little work; ours: under 2 % of the mistuned motor's"
  - key: work_tuned_over_soft
    figure: "tuned gross motor work / K* = 0.5 K_eff gross work"
    kind: at_most
    target: 0.02
    source: "seed 000 §III-B: in the ideal (tuned) setting the motor does very little work; ours: under 2 % of the mistuned motor's"
  - key: work_tuned_over_spring_energy
    figure: "tuned gross motor work per cycle / peak spring energy 1/2 K_eff A^2"
    kind: at_most
    target: 0.01
    source: "seed 000 §III-B: tuned, the springs store and release most of the energy; ours: motor work under 1 % of the peak spring energy per cycle"

# ---------------------------------------------------------------------------------------------------
# Seed 001 §2 and §4.3: the Raibert hopper on the AMASC knee (issue 6). The paper shows these runs as
# plots only (Fig. 16); the numeric targets are issue 6's.

hopper_in_place:
  - key: simulated_time
    figure: "simulated time without a fall"
    unit: s
    kind: at_least
    target: "{end_s}"
    source: "ours: issue 6 asks 60 s of hopping in place without a fall"
  - key: hops
    figure: "hops in 60 s"
    kind: at_least
    target: 100
    source: "ours: a 1.1 m apex gives about 2 hops per second; fewer than 100 in 60 s means it stopped hopping"
  - key: apex_error
    figure: "apex height: worst |error| / command after 5 s"
    kind: at_most
    target: 0.05
    source: "ours: issue 6 asks the apex within 5 % of the command (seed 001 §4.3's energy law sets it, the paper gives no tolerance)"
  - key: apex_mean
    figure: "apex height: mean after 5 s"
    unit: m
    kind: reported
    describe: "command {apex_m} m"
    source: "ours: the mean beside the command, for reading apex_error"
  - key: pitch_max
    figure: "body pitch: max |pitch| over the run"
    unit: deg
    kind: at_most
    target: 5.0
    source: "ours: issue 6 asks the body pitch within ±5° (Raibert's attitude servo during stance, seed 001 §4.3)"
  - key: stance_mean
    figure: "stance duration: mean after 5 s"
    unit: s
    kind: reported
    source: "seed 001 §4.3 states no stance time; reported for the terrain experiment's rigid reference"
  - key: drift
    figure: "drift: final body x"
    unit: m
    kind: reported
    source: "ours: hopping in place should not travel; no target because a slow drift is not a failure"
  - key: work_per_s
    figure: "positive actuator work per second (in place: COT is undefined, d ≈ 0)"
    unit: W
    kind: reported
    source: "ours: the energy figure when COT W+/(M g d) has no distance d; seed 001 gives no energy numbers"
  - key: lockstep_speed
    figure: "lockstep speed (plant + raibert + set-point law, 3 processes, recorded)"
    unit: x real time
    kind: above
    target: 1
    describe: "> 1 at 1 kHz"
    source: "ours: the three-process 1 kHz lockstep stack must run faster than real time"
  - &hopper_cot
    key: cot
    figure: "{label}: mechanical cost of transport W+/(M g d)"
    kind: reported
    source: "ours: seed 001 gives no cost of transport; reported so runs and knees compare"
  - &hopper_cot_net
    key: cot_net
    figure: "{label}: net cost of transport W/(M g d)"
    kind: reported
    source: "ours: seed 001 gives no cost of transport; reported so runs and knees compare"

hopper_running:
  - key: no_fall
    figure: "no fall"
    kind: flag
    source: "ours: issue 6 asks the speed changes without a fall"
  - key: speed_error
    figure: "{v} m/s: worst |v_flight - v*| from the 6th hop on"
    unit: m/s
    kind: at_most
    target: 0.05
    source: "ours: issue 6 asks the flight speed within 0.05 m/s of each command (Raibert foot placement, seed 001 §4.3)"
  - key: hops_to_settle
    figure: "{v} m/s: hops until within 0.05 m/s for good"
    unit: hops
    kind: at_most
    target: 5
    describe: "<= 5"
    source: "ours: issue 6 asks each new speed within 5 hops"
  - key: stride_speed
    figure: "{v} m/s: mean stride-average speed from the 6th hop on"
    unit: m/s
    kind: reported
    source: "ours: touchdown-to-touchdown speed, beside the flight speed the targets use"
  - key: body_speed_error
    figure: "{v} m/s: worst |body v_x at apex - v*| from the 6th hop on"
    unit: m/s
    kind: reported
    source: "ours: the body's own v_x includes the leg-swing recoil (up to 0.04 m/s), so it is only reported"
  - key: pitch_max
    figure: "body pitch: largest |θ| after 5 s"
    unit: deg
    kind: reported
    source: "ours: running pitches the body with each leg swing; no target in seed 001 or issue 6"
  - *hopper_cot
  - *hopper_cot_net

hopper_fig16:
  - key: stable
    figure: "γ = {gamma}, {knee} knee: stable for {dur} s"
    kind: flag
    source: "seed 001 §4.3: the robot keeps running with the AMASC knee, no controller change"
  - key: apex
    figure: "γ = {gamma}, {knee} knee: hop (apex) height"
    unit: m
    kind: reported
    source: "seed 001 Fig. 16 shows the hop height for both knees as a plot, no value"
  - key: stride
    figure: "γ = {gamma}, {knee} knee: stride length"
    unit: m
    kind: reported
    source: "seed 001 Fig. 16 shows the stride length for both knees as a plot, no value"
  - key: speed
    figure: "γ = {gamma}, {knee} knee: flight speed"
    unit: m/s
    kind: reported
    source: "ours: the commanded 1 m/s, for reading the stride length"
  - key: apex_amasc_minus_ideal_paper_law
    figure: "γ = {gamma}: AMASC − ideal hop height (paper: slightly lower)"
    unit: m
    kind: below
    target: 0
    describe: "< 0"
    source: "seed 001 §4.3 / Fig. 16: with the AMASC the hopping height decreases slightly (its set-point cannot change instantly)"
  - key: stride_amasc_minus_ideal_paper_law
    figure: "γ = {gamma}: AMASC − ideal stride length (paper: slightly lower)"
    unit: m
    kind: below
    target: 0
    describe: "< 0"
    source: "seed 001 §4.3 / Fig. 16: with the AMASC the stride length decreases slightly"
  - key: apex_amasc_minus_ideal_loss_estimate
    figure: "γ = {gamma}: AMASC − ideal hop height (loss estimate closes the gap)"
    unit: m
    kind: reported
    source: "ours: the apex-energy loss estimate (γ > 0) learns the knee's shortfall and hides it by design"
  - key: stride_amasc_minus_ideal_loss_estimate
    figure: "γ = {gamma}: AMASC − ideal stride length (loss estimate closes the gap)"
    unit: m
    kind: reported
    source: "ours: the apex-energy loss estimate (γ > 0) learns the knee's shortfall and hides it by design"
  - *hopper_cot
  - *hopper_cot_net

hopper_terrain:
  - key: no_fall
    figure: "{label}: no fall"
    kind: flag
    source: "ours: issue 6 asks the rigid-to-soft transition without a fall"
  - key: rigid_stance
    figure: "{label}: rigid-ground stance duration"
    unit: s
    kind: reported
    source: "ours: the rigid-ground reference the soft-ground changes are relative to"
  - key: rigid_apex
    figure: "{label}: rigid-ground apex height"
    unit: m
    kind: reported
    source: "ours: the rigid-ground reference the soft-ground changes are relative to"
  - key: soft_stance_change
    figure: "{label}: soft-ground stance change (last 5 hops)"
    kind: reported
    source: "seed 001 §2: on a softer surface the gait changes unless the leg stiffness changes; no value given"
  - key: soft_apex_change
    figure: "{label}: soft-ground apex change (last 5 hops)"
    kind: reported
    source: "seed 001 §2: on a softer surface the gait changes unless the leg stiffness changes; no value given"
  - key: adapted_stance_change
    figure: "{label}: worst |stance change| from the 4th soft hop on"
    kind: at_most
    target: 0.05
    source: "seed 001 §2: changing the leg stiffness keeps the gait on soft ground; ours: stance within 5 % of rigid from the 4th hop"
  - key: adapted_apex_change
    figure: "{label}: worst |apex change| from the 4th soft hop on"
    kind: at_most
    target: 0.05
    source: "seed 001 §2: changing the leg stiffness keeps the gait on soft ground; ours: apex within 5 % of rigid from the 4th hop"
  - key: unadapted_change
    figure: "{label}: largest |change| of stance or apex on soft ground (markedly)"
    kind: at_least
    target: 0.05
    source: "seed 001 §2: without adaptation the soft ground changes the gait (hopping height, stride, speed); ours: by at least 5 %"
  - *hopper_cot
  - *hopper_cot_net
  - key: lockstep_speed
    figure: "{label}: lockstep speed (plant + scheduler + raibert + set-point law, 4 processes, recorded)"
    unit: x real time
    kind: reported
    source: "ours: the four-process stack's speed, reported (the in-place experiment holds the speed target)"

# ---------------------------------------------------------------------------------------------------
# Seed 002: the 400 g quadruped, its CPG and the leg-variant schedule (issue 7)

quadruped_sweep:
  - key: trot_speed_fit_r2
    figure: "trot_speed_fit_r2_{variant}"
    kind: at_least
    target: 0.8
    source: "seed 002 §V-C / Fig. 10: a nearly linear increase of trot speed with frequency; ours: R² ≥ 0.8 as 'nearly linear'"
  - key: trot_speed_fit_slope
    figure: "trot_speed_fit_slope_{variant}"
    unit: m/s per Hz
    kind: at_least
    target: 0
    source: "seed 002 §V-C / Fig. 10: the trot speed increases with frequency"
  - key: max_trot_speed
    figure: "max_trot_speed_m_per_s"
    unit: m/s
    kind: within_rel
    target: 0.52
    tolerance: 0.25
    source: "seed 002 abstract / §V-C: maximum trot speed about 0.52 m/s; ±25 % for the simulation (the paper's own sim-vs-real error is 12.7 % on average)"
    paper: 0.52
  - key: best_trot_cot
    figure: "best_trot_cot_mechanical"
    kind: at_most
    target: 3.2
    source: "seed 002 abstract: COT 3.2 from the electrical power (incl. motor and driver losses); ours is the mechanical COT, so it must lie below"
    paper: 3.2
  - key: stiffness_effect_4hz
    figure: "stiffness_effect_trot_4hz_speed_pct"
    unit: "%"
    kind: at_least
    target: 10
    source: "seed 002 §V-C: at 4 Hz the best leg trots 37.1 % faster than the worst; ours: at least 10 % (an 'obvious impact')"
    paper: 37.1
  - key: max_stiffness_effect
    figure: "max_stiffness_effect_pct"
    unit: "%"
    kind: at_least
    target: 10
    source: "seed 002 abstract: leg stiffness has an obvious impact on speed and COT (37.1 % speed, 62.0 % COT at 4 Hz); ours: at least 10 % at some frequency"
    paper: 62.0
  - key: pronk_s1_3hz_height_gain
    figure: "pronk_s1_3hz_height_gain_m"
    unit: m
    kind: at_least
    target: 0.002
    source: "seed 002 §V-B / Fig. 9: the S1 leg resonates at 3 Hz, a small but noticeable height gain; ours: at least 2 mm"
  - key: pronk_s1_4hz_height_gain
    figure: "pronk_s1_4hz_height_gain_m"
    unit: m
    kind: at_most
    target: "{gain_3hz}"
    source: "seed 002 §V-B: at higher frequency the knee servos cannot keep up and the height drops (below the 3 Hz gain)"
  - key: fastest_variant_changes
    figure: "fastest_variant_changes_with_frequency"
    unit: variants
    kind: above
    target: 1
    describe: "> 1 (paper §VI-C)"
    source: "seed 002 §V-C: the best performing leg changes as a function of frequency"

quadruped_de_fit:
  - key: replay_vs_stack
    figure: "replay_vs_stack_end_position_error_m"
    unit: m
    kind: at_most
    target: 1.0e-9
    source: "ours: the in-process replay of the recorded commands must reproduce the stack run, or the fit fits something else"
  - key: fitted_damping
    figure: "fitted_damping_nm_s_per_rad"
    unit: N m s/rad
    kind: within_rel
    target: "{hidden}"
    tolerance: 0.10
    source: "seed 002 §V-D: differential evolution fits the unknown leg damping to measured speed and peak height; ours: recover a hidden value within 10 %"
  - key: fitted_damping_error
    figure: "fitted_damping_error_pct"
    unit: "%"
    kind: at_most
    target: 10
    source: "seed 002 §V-D; ours: the same 10 % as a percentage"
  - key: fit_cost
    figure: "fit_cost_pct"
    unit: "%"
    kind: at_most
    target: 1.0
    source: "seed 002 §V-D minimises the % errors of speed and peak height (12.7 % on the real robot); ours: under 1 % on a simulated 'measurement'"

cpg_gait_switch:
  - key: eq6_settle
    figure: "eq6_duty_factor_99pct_settle_s"
    unit: s
    kind: at_most
    target: 1.0
    source: "seed 002 §III eq. (6): α_p = 10 keeps the settling time within a second (99 % in ln(100)/10 = 0.46 s)"
  - key: switch_predicted_alpha1
    figure: "gait_switch_predicted_s_alpha1"
    unit: s
    kind: reported
    source: "ours: pronk -> trot (Δψ = π) through two first-order stages, ψ smoothed by eq. (6) at α_p = 10, then the phase differences at 4 α_φ (eq. (1) linearised, Laplacian of K4); time to 0.05 rad"
  - key: switch_settle_alpha1
    figure: "gait_switch_phase_settle_s_alpha1"
    unit: s
    kind: between
    target: ["{lo}", "{hi}"]
    source: "ours: issue 14 asks: a switch settles within 1.5x its two-stage prediction (gait_switch_predicted_s_alpha1; ± 2 samples of 10 ms); sin x ≤ x makes the real coupling slower than the linear one, never faster"
  - key: switch_pair_alpha1
    figure: "switch_{from}_to_{to}_s_alpha1"
    unit: s
    kind: between
    target: ["{lo}", "{hi}"]
    source: "ours: issue 14 asks: every gait pair (pure CPG, 100 Hz, paper's α_φ = 1) within [pred, 1.5 pred] of its own Δψ's two-stage prediction"
  - key: worst_switch_ratio_alpha1
    figure: "worst_switch_measured_over_predicted_alpha1"
    kind: at_most
    target: 1.5
    source: "ours: issue 14 asks: measured / predicted switch time over every gait pair ≤ 1.5"
  - key: random_start_worst_s_alpha1
    figure: "random_start_worst_s_alpha1"
    unit: s
    kind: at_most
    target: 4.0
    source: "ours: issue 14 asks: a random start converges within 4 s at any frequency (f does not enter the phase differences of eq. (1))"
  - key: random_start_1hz_alpha1
    figure: "random_start_worst_cycles_1hz_alpha1"
    unit: cycles
    kind: at_most
    target: 5
    source: "ours: issue 14 (issue 7's target kept at 1 Hz): a random start converges within 5 cycles"
  - key: worst_switch_fast_switch
    figure: "worst_switch_any_gait_pair_s_fast_switch"
    unit: s
    kind: at_most
    target: 1.0
    source: "ours: issue 14 asks: the fast_switch preset (α_φ = 2.55) meets issue 7's 1 s switch over every gait pair"
  - key: random_start_cycles_fast_switch
    figure: "random_start_worst_cycles_1_to_4hz_fast_switch"
    unit: cycles
    kind: at_most
    target: 5
    source: "ours: issue 14 asks: the fast_switch preset meets issue 7's 5-cycle convergence at 1–4 Hz"
  - key: worst_switch_ratio_fast_switch
    figure: "worst_switch_measured_over_predicted_fast_switch"
    kind: at_most
    target: 1.5
    source: "ours: issue 14 asks: the two-stage prediction holds for the preset's α_φ too"
  - key: smallest_alpha
    figure: "smallest_alpha_phi_meeting_issue_7_targets"
    unit: rad/s
    kind: within
    target: "{preset}"
    tolerance: 0.025
    source: "ours: the smallest α_φ (0.05 steps) meeting issue 7's switch and convergence targets, recomputed, is the shipped fast_switch preset; the paper keeps α_φ = 1"
  - key: switch_settle_fast_switch
    figure: "gait_switch_phase_settle_s_fast_switch"
    unit: s
    kind: at_most
    target: 1.0
    source: "ours: issue 14 asks: the pronk -> trot switch through the stack with fast_switch within issue 7's 1 s"
  - key: switch_settle_fast_switch_vs_prediction
    figure: "gait_switch_phase_settle_s_fast_switch_vs_prediction"
    unit: s
    kind: between
    target: ["{lo}", "{hi}"]
    source: "ours: issue 14 asks: the same switch within [pred, 1.5 pred] of its prediction at the preset's α_φ"
  - key: phases_in_range
    figure: "phases_in_0_2pi"
    kind: flag
    describe: "all samples in [0, 2π)"
    source: "seed 002 §III eq. (1): the phases are wrapped into [0, 2π)"
  - key: max_phase_increment
    figure: "max_phase_increment_rad"
    unit: rad
    kind: at_most
    target: "{bound}"
    source: "ours: eq. (1) bounds a 10 ms step by (2π f + 3 α_φ) dt (coupling of 3 oscillators): a larger jump is a wrap or a reset"
  - key: rclpy_received_at
    figure: "rclpy_switch_received_at_s"
    unit: s
    kind: at_least
    target: "{send_at}"
    source: "ours: the rclpy GaitCommand is stamped for its send time; it must not act earlier"
  - key: rclpy_pronk_error_before
    figure: "rclpy_pronk_phase_error_before_switch_rad"
    unit: rad
    kind: at_most
    target: "{tol}"
    source: "ours: before the switch the phases hold ψ_pronk within the settling tolerance"
  - key: rclpy_trot_error_after
    figure: "rclpy_trot_phase_error_from_2s_after_switch_rad"
    unit: rad
    kind: at_most
    target: "{tol}"
    source: "ours: 2 s after the switch the phases hold ψ_trot within the settling tolerance"
  - key: rclpy_switch_settle_alpha1
    figure: "rclpy_switch_phase_settle_s_alpha1"
    unit: s
    kind: between
    target: ["{lo}", "{hi}"]
    source: "ours: issue 14 asks: the live switch settles like the scheduled one, within [pred, 1.5 pred] (gait_switch_predicted_s_alpha1)"

quadruped_stiffness_schedule:
  - key: speed_after_vs_best_fixed
    figure: "scheduled_speed_after_vs_best_fixed_rel_error"
    kind: at_most
    target: 0.10
    source: "seed 002 §V-C: the best leg changes with frequency, so a schedule should match the best fixed leg at each frequency; ours: within 10 %"
  - key: final_variant_is_best
    figure: "scheduled_final_variant_is_best_fixed_at_3hz"
    kind: flag
    describe: "= {best} (fastest fixed variant at {f1} Hz)"
    source: "ours: after the change to 3 Hz the schedule must pick the fastest fixed variant of the sweep table"
  - key: speed_before_vs_best_fixed
    figure: "scheduled_speed_before_vs_best_fixed_rel_error"
    kind: at_most
    target: 0.10
    source: "ours: before the change (4 Hz) the scheduled robot must trot like the best fixed leg, within 10 %"
  - key: gain_over_s3
    figure: "scheduled_gain_over_keeping_s3_pct"
    unit: "%"
    kind: at_least
    target: 10
    source: "ours: scheduling must be worth it: at least 10 % faster than keeping the 4 Hz leg (S3) at 3 Hz"
  - key: leg_change_delay
    figure: "leg_change_after_frequency_change_s"
    unit: s
    kind: at_most
    target: 1.0
    source: "ours: the scheduler waits for eq. (6)'s ramp and 0.3 s of steady frequency; the change must follow within 1 s"

# ---------------------------------------------------------------------------------------------------
# Real time (issue 16): the nodes' own figures (tendon_contract::realtime), idle vs CPU hog, normal vs SCHED_FIFO

realtime_jitter:
  - key: late_commands_idle
    figure: "late commands (arrived after the next command tick was due), 2-process SEA at 1 kHz, idle, {sched}"
    unit: "%"
    kind: at_most
    target: 0.1
    source: "ours: issue 16's goal for the 2-process SEA loop on an idle machine, under 0.1 % late commands at 1 kHz"
  - key: late_commands_hog
    figure: "late commands, 2-process SEA at 1 kHz, CPU hog, {sched}"
    unit: "%"
    kind: reported
    source: "ours: what a busy-looping process per CPU does to the loop; shown for the table of issue 16, not judged"
  - key: plant_jitter_p50
    figure: "plant tick jitter p50, {load}, {sched}"
    unit: µs
    kind: reported
    source: "ours: actual − scheduled tick start on the plant's monotonic clock (timerfd wake-up); reported for the table of issue 16"
  - key: plant_jitter_p99
    figure: "plant tick jitter p99, {load}, {sched}"
    unit: µs
    kind: reported
    source: "ours: as p50; the tail is what a loaded machine changes"
  - key: plant_jitter_max
    figure: "plant tick jitter max, {load}, {sched}"
    unit: µs
    kind: reported
    source: "ours: as p50; one stall of the machine sets it, so it is shown, not judged"
  - key: command_age_p50
    figure: "command age at application p50, {load}, {sched}"
    unit: µs
    kind: reported
    source: "ours: time since t_k of the command in effect at each command tick; at least one period for an answer to t_k applied at t_k+1"
  - key: command_age_p99
    figure: "command age at application p99, {load}, {sched}"
    unit: µs
    kind: reported
    source: "ours: as p50; above two periods means a command tick held an older command"
  - key: command_age_max
    figure: "command age at application max, {load}, {sched}"
    unit: µs
    kind: reported
    source: "ours: as p50; bounded by the watchdog's maximum age (3 periods) before the safe command takes over"
  - key: round_trip_p50
    figure: "state → command round trip p50, {load}, {sched}"
    unit: µs
    kind: reported
    source: "ours: arrival of the command stamped t_k − publication of state t_k, both on the plant's clock"
  - key: round_trip_p99
    figure: "state → command round trip p99, {load}, {sched}"
    unit: µs
    kind: reported
    source: "ours: as p50, the tail of the same round trip"
  - key: missing_commands
    figure: "missing commands (command ticks with nothing fresh), {load}, {sched}"
    unit: "%"
    kind: reported
    source: "ours: the state topic is best-effort keep-last 1, so a late state or command shows up here (issue 16 measured ~10 % before the timerfd tick)"
  - key: compute_p99
    figure: "plant compute per tick p99 (outputs, publish, apply, 5 RK4 steps), {load}, {sched}"
    unit: µs
    kind: reported
    source: "ours: must stay well below the 1000 µs period; reported"
  - key: controller_jitter_p99
    figure: "controller tick jitter p99 (state arrival against its best-case phase), {load}, {sched}"
    unit: µs
    kind: reported
    source: "ours: the controller's own view of the same loop; includes the plant's jitter and the transport"
  - key: controller_late
    figure: "controller late states (jitter above one period), {load}, {sched}"
    unit: "%"
    kind: reported
    source: "ours: reported beside the plant's late commands"
  - key: fifo_obtained
    figure: "SCHED_FIFO 50 and mlockall obtained by plant and controller"
    kind: flag
    source: "ours: these machines grant SCHED_FIFO to root (shared/NOTES.md); a refusal would make the FIFO cells meaningless"

fault_malformed_cdr:
  - key: undecodable_counted
    figure: "plant's undecodable_samples vs the {sent} truncated / huge-length samples the rogue sent"
    kind: within
    target: "{sent}"
    tolerance: 0
    source: "ours: issue 16 (bad network input): every malformed sample is refused and counted; reliable QoS and the rogue's wait for acknowledgments make the count exact"
  - key: nan_refused
    figure: "plant's rejected_commands vs the {sent} NaN commands the rogue sent"
    kind: within
    target: "{sent}"
    tolerance: 0
    source: "ours: issue 16: a NaN voltage decodes but is refused by the plant adapter, counted, and the safe command applies"
  - key: clean_run_refused
    figure: "samples refused in the clean run (undecodable + rejected)"
    kind: at_most
    target: 0
    source: "ours: the counters must count only bad input: the same loop without the rogue refuses nothing"
  - key: refusal_log_lines
    figure: "log lines about refusals, for {refusals} refused samples"
    kind: at_most
    target: 24
    source: "ours: each counter logs its refusals 1, 2, 4, ... (about log2 n lines each, two counters): a rogue at 400 Hz must not flood the log"
  - key: applied_finite
    figure: "every motor command the plant applied was finite ({n} states)"
    kind: flag
    source: "ours: issue 16: nothing non-finite reaches the plant"
  - key: rms_with_rogue
    figure: "force-tracking RMS error with the rogue (clean run {clean:.2} N)"
    unit: N
    kind: at_most
    target: "{limit}"
    describe: "<= 1.5 x clean + 1 N = {limit:.2} N"
    source: "ours: a refused sample changes nothing (the last good command holds); 1.5 x + 1 N covers the spread of real-time runs on a shared 2-core machine"
  - key: peak_u_with_rogue
    figure: "peak applied |u| with the rogue (clean run {clean:.3} V)"
    unit: V
    kind: at_most
    target: "{limit}"
    describe: "<= 1.2 x clean + 0.1 V = {limit:.3} V"
    source: "ours: a malformed or NaN command must never drive the motor harder than the clean loop does"
  - key: no_panic
    figure: "no node panicked (clean and rogue runs)"
    kind: flag
    source: "ours: issue 16: bad network input must never panic a node"

fault_plant_crash:
  - key: said_after
    figure: "{mode}: the controller says it stopped commanding, after the plant's SIGKILL (silence limit {limit} s)"
    unit: s
    kind: between
    target: ["{lo}", "{hi}"]
    source: "ours: issue 16 (plant crash): controllers stop commanding and say why, once the silence exceeds the limit (real time: realtime.watchdog_s; lockstep: 2 x upstream_timeout_s), checked every 50 ms"
  - key: silences
    figure: "{mode}: state silences the controller counted"
    kind: within
    target: 1
    tolerance: 0
    source: "ours: one silence, logged once when it starts (not once per watchdog fire)"
  - key: safe_after_kill
    figure: "{mode}: largest |u| commanded more than 50 ms after the kill ({n} commands)"
    unit: V
    kind: at_most
    target: 0
    source: "ours: after the plant died only the safe output (0 V) goes out: the watchdog's in real time, none in lockstep"
  - key: dead_node_named
    figure: "{mode}: the launcher names the dead plant and its signal"
    kind: flag
    source: "ours: issue 16: the launcher names the dead node"
  - key: launch_clean
    figure: "{mode}: the launch ends at its duration and every other node exits on SIGINT"
    kind: flag
    source: "ours: issue 16: nothing hangs (no node needs SIGKILL after the grace)"
  - key: bag_finished
    figure: "{mode}: the recorder's bag is finished ({files} files, every one read through its summary and indexes)"
    kind: flag
    source: "ours: the recorder stops on SIGINT and writes the footer, so the bag opens in seeking readers (Foxglove)"
  - key: states_recorded
    figure: "{mode}: states recorded (before the kill)"
    kind: at_least
    target: 1000
    source: "ours: the 2 s before the kill at 1 kHz are in the bag (real time about 2000 states; lockstep more)"
