# rgbdvo run configuration: every key, with its default. `rgbdvo run --config FILE`;
# command-line options override the file.
source: synth:textured          # tum:DIR | synth:NAME | openni2: | openni2:URI | openni2:FILE.oni
#camera: ros_default            # default: the source's own camera (a folder's camera.yaml, ROS default for TUM); a preset (ros_default, tum_fr1, tum_fr2, tum_fr3) or a map:
#camera: {preset: tum_fr1, depth_scale: 5000, rolling_shutter_ms: 15, distortion: [0, 0, 0, 0, 0]}  # rolling_shutter_ms: colour readout time (0 = global shutter)
params: keyframe                # keyframe (the keyframe method) | manual | op1 | op2 (the paper's method) | a YAML file | a map of parameter: value
#params: {akaze_sublevels: 2, tau_a: 0.002}   # the previous keyframe defaults (the default 1 sublevel at tau 0.00115 costs about 0.6x of them and is more accurate on fr1 and the renders: core/README_vo.md)
T_body_camera:                  # camera-to-body extrinsic applied to the LCM poses (lcm/README.md)
  translation: [0, 0, 0]        # camera origin in the body frame (x forward, y left, z up), metres
  rpy_deg: [-90, 0, -90]        # R_body_camera = Rz(yaw) Ry(pitch) Rx(roll), or quaternion_wxyz: [w, x, y, z];
                                # this default: the camera at the body origin looking along body x
runtime:
  queue_capacity: 4             # frames between capture and VO; when full the oldest is dropped
  realtime: false               # pace replay at the recorded rate
lcm:
  url: ""                       # "" = off; memq:// (in-process), udpm://239.255.76.67:7667?ttl=0
  pose_channel: RGBDVO_POSE
  odometry_channel: RGBDVO_ODOMETRY
  tuning_channel: RGBDVO_TUNING
  info_channel: RGBDVO_INFO     # rgbdvo.info_t, once at the start: version, source, parameters, T_body_camera
  host_utime: false             # true: pose_t/odometry_t utime = host wall clock at the frame's receipt (else the source's clock)
online_tuner:
  enabled: false
  trigger_survivors: 50         # launch a job when fewer keypoints survive both RANSAC loops
  window: 10                    # recent frames a job evaluates on (those the VO detected)
  min_window: 4                 # a job needs this many detected frames in the window (left out: min(4, window))
  budget_ms: 1000               # a job's time budget; the best found by then is applied
  apply_early: true             # hand the first improving best to the VO at once, then refine it
  passed_frames: 5              # a job ends, applying nothing, once this many frames in a row since its
                                # trigger kept trigger_survivors (the shortage passed); 0 = never
  cooldown_s: 2.0               # no new job until this long after the last one ended
  threads: 1                    # tuner workers (on a 2-core robot the VO keeps one core)
  particles: 12
  iterations: 5                 # PSO iterations after the initial swarm
  stall_iterations: 3           # stop after this many iterations without improvement (0 = never)
  tau_lo: 0.0003                # tau_A search box; tau_lo is also the live VO's detection floor
  tau_hi: 0.004
  knob: none                    # second AKAZE knob: none | sublevels | diffusivity | octaves (re-detects)
  knob_lo: 0                    # the knob's box; 0 and 0 = its default box (sublevels, octaves 2..6; diffusivity 0..3)
  knob_hi: 0
  tune_ransac: false            # also search d_e1_m, gamma_o1, d_e2_m, gamma_o2
  max_previous_bests: 11        # seeds from earlier jobs (at most particles - 1)
  min_gain: 0                   # apply only when the best's fitness is lower by more than this
  min_shortfall_gain: 0.02      # fitness self: ... and the demanding frames' survivor shortfall drops by this much
  seed: 1                       # PSO seed of job k is seed + k
  swap_reserve_ms: -1           # time kept for the swap at the end of the budget; < 0: p90 of recent frame times
  prewarm_tables: true          # between jobs, build consecutive frames' distance tables on the tuner thread
  apply: true                   # false: dry run (jobs run and report; nothing is handed to the VO)
  trim_heap: true               # after each job, return the allocator's free pages to the system
  restore: true                 # when the scene is rich again, check whether the off-line parameters do
  restore_survivors: 500        # ... after restore_frames frames in a row with at least this many survivors
  restore_frames: 4             # (left out: min(4, window))
  restore_max_shortfall: 0.05   # ... and restore them when their survivor shortfall is at most this
  fitness: self                 # self (self-supervised) | rpe (window RPE; needs ground truth)
  target_survivors: 250         # survivors a frame should keep (the fitness' shortfall term)
  nice: 19                      # niceness of the tuner threads (Linux; the VO thread wins a shared core)
  opencv_threads: 0             # OpenCV threads with the tuner on: 0 = OpenCV's default (the VO on every
                                # core, the niced tuner in the gaps); 1 = AKAZE on one core, the tuner on
                                # the other: jobs apply sooner, the VO is ~1.35x slower (README_online.md)
  cpu: auto                     # pin the tuner's threads: auto (the last CPU when opencv_threads is 1),
                                # none, or a CPU number
