# The settlement forecast band after one increment: an ensemble of posterior draws of the
# settlement law (each draw its own alpha, beta and factor field on alpha, `track-twin calibrate`),
# all applied to the same passage deflections as the nominal loop (track/settlement).
# Settlements are positive DOWN; quantiles are over the draws.

std_msgs/Header header      # stamp: the stamp of the increment's track/settlement; frame_id: "track"
uint32 iteration            # settlement-loop iteration (0 = before any increment) [-]
float64 load_cycles         # accumulated load cycles N after this increment [cycles]
float64 delta_cycles        # cycles Delta N applied in this increment [cycles], 0 at iteration 0
string law                  # settlement law of the posterior, e.g. "guerin"
string posterior_file       # the posterior the draws are from (as given to the node)
uint32 seed                 # seed of the rule that chose the draws [-]
uint32[] draw_index         # index of each ensemble member among the posterior's draws [-]

float64[] sleeper_x_m       # abscissae of the sleepers [m], strictly increasing
float64[] settlement_p05_m  # 5 % quantile of the settlement under each sleeper [m]
float64[] settlement_p50_m  # median [m]
float64[] settlement_p95_m  # 95 % quantile [m]

float64[] segment_start_m   # start abscissa of each 200 m segment [m]
float64[] segment_sd_p05_m  # 5 % quantile of the SD of D1 level per segment [m]
float64[] segment_sd_p50_m  # median [m]
float64[] segment_sd_p95_m  # 95 % quantile [m]

float64[] draw_settlement_max_m  # per ensemble member: largest settlement [m], positive DOWN
float64[] draw_d1_max_m          # per ensemble member: max |D1 longitudinal level| of its geometry [m]
