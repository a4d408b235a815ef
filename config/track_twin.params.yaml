# ROS 2 parameters of every track_twin node (`--params-file config/track_twin.params.yaml`).
# The physics (track, vehicle, traffic, profile, settlement law, loop) is the scenario YAML named
# by `config_file` ("" = the paper's case; config/paper.yaml spells it out); every node of one
# graph must name the same file.  `track-twin run` passes config_file, autostart:=false and
# wait_subscribers:=2 on the command line (those win over this file), and run_id:=<the run's id>.
# Every node (the recorder and the player too) also takes diagnostics_period_s: [s] period of its
# heartbeat status on diagnostics, 1.0 by default, 0 = none (the launcher stops a run whose node
# has been silent for --heartbeat-timeout, 5 s: keep the period well below it).
settlement_accumulator:
  ros__parameters:
    config_file: ""
    autostart: true            # publish the initial geometry at start (false: wait for ~/reset)
    n_max: .nan                # [cycles] stop at this N; NaN = prediction.n_max of config_file
    y_max: .nan                # [m] stop at this settlement; NaN = prediction.y_max
    delta_cycles: .nan         # [cycles] ΔN per iteration; NaN = prediction.delta_cycles
    publish_clock: false       # publish /clock = service time (N / traffic rate since N = 0), for use_sim_time
    traffic_rate: .nan         # [axles/day] read-only: NaN = prediction.traffic_rate (the graph's one rate); another value is refused
    replay_plan: ""            # a replay plan (JSON) for measured traffic (track-twin replay --ros); "" = the config's traffic
    posterior_file: ""         # a `track-twin calibrate` posterior.json: also run an ensemble of its draws (track/settlement_band); "" = none
    ensemble_size: 20          # posterior draws in the ensemble (with posterior_file)
    ensemble_seed: 0           # seed of the choice of the draws (with posterior_file)
    diagnostics_period_s: 1.0  # [s] heartbeat on diagnostics; 0 = none
train_passage:
  ros__parameters:
    config_file: ""
    vehicle_state_samples: 20  # vehicle/state messages per passage (decimated), 0 = none
    wait_subscribers: 0        # publish train/passage once this many subscriptions are matched
    wait_timeout_s: 10.0       # [s] longest such wait
    measured_traffic: false    # replay: each geometry runs with the train of replay/train; field/sensors predicted
    chainage_origin_m: 0.0     # [m] replay: chainage of the model's x = 0
    diagnostics_period_s: 1.0  # [s] heartbeat on diagnostics; 0 = none
track_response:
  ros__parameters:
    config_file: ""
    backend: auto              # auto | c | numpy
    wait_subscribers: 0
    wait_timeout_s: 10.0
    diagnostics_period_s: 1.0
irregularity_monitor:
  ros__parameters:
    config_file: ""
    line_speed_kmh: .nan       # [km/h] NaN = irregularity.line_speed_kmh, else the traffic speed
    traffic_rate: .nan         # [axles/day] read-only: NaN = prediction.traffic_rate; another value is refused
    start_date: ""             # read-only: "" = prediction.start_date (none: no dates); another value is refused
    trend_window: 2            # geometries in the least-squares D1 trend
    survey_rail: mean          # rail of a measured survey (field/survey) judged: left | right | mean
    survey_segment_origin_m: .nan  # [m] chainage of the survey segments' origin; NaN = the first survey's first chainage rounded down to 200 m
    survey_max_gap_m: 4.0      # [m] longest gap of a measured survey interpolated
    diagnostics_period_s: 1.0  # [s] heartbeat on diagnostics; 0 = none
comparison:
  ros__parameters:
    config_file: ""
    rail: mean                 # survey rail compared: left | right | mean
    search_m: 5.0              # [m] registration search range of a survey against the first
    max_lag_s: 0.02            # [s] largest time shift searched to align a passage
    diagnostics_period_s: 1.0  # [s] heartbeat on diagnostics; 0 = none
recorder:
  ros__parameters:
    chunk_size: 1048576        # [B]
    flush_period_s: 1.0        # [s] what a kill -9 can lose at most
    compression: zstd          # zstd | lz4 | none
    diagnostics_period_s: 1.0  # [s] heartbeat on diagnostics; 0 = none
player:                        # replays a bag (python -m track_twin.nodes.player -p bag:=DIR)
  ros__parameters:
    rate: 1.0                  # recorded pace x rate; 0 = as fast as possible
    start_offset_s: 0.0        # [s] from the bag's first message
    duration_s: .nan           # [s] NaN = to the end
    loop: false
    clock: false               # publish /clock from the bag's log times (for use_sim_time)
    clock_hz: 40.0             # [Hz] /clock ticks between messages
    wait_subscribers: 0        # start once every played topic has this many subscriptions
    wait_timeout_s: 10.0       # [s] longest such wait (and for acknowledgements at the end)
    linger_s: 0.0              # [s] stay up after the end so late joiners get latched topics
