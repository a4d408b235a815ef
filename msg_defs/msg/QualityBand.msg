# When the section reaches the EN 13848 alert and intervention limits, with the band over the
# ensemble of posterior draws (track/settlement_band): per draw the same rule as
# TrackQuality.cycles_to_* (interpolated in the draw's D1-max history when reached, else
# extrapolated along its trend when it worsens), then the 5/50/95 % quantiles over the draws.
# A draw that does not reach the limit counts as "later than any"; a quantile that falls on such
# draws is NaN (cycles) and "" (date).

std_msgs/Header header      # stamp: the band's stamp; frame_id: "track"
uint32 iteration            # settlement-loop iteration of the evaluated band [-]
float64 load_cycles         # load cycles N [cycles]
uint32 ensemble_size        # draws in the ensemble [-]

float64 alert_limit_m              # AL, isolated defect, mean-to-peak [m]
float64 intervention_limit_m       # IL, isolated defect, mean-to-peak [m]

float64 d1_max_p05_m        # 5 % quantile of max |D1| over the section [m]
float64 d1_max_p50_m        # median [m]
float64 d1_max_p95_m        # 95 % quantile [m]

float64 cycles_to_alert_limit_p05         # load cycles N at which AL is reached, 5 % [cycles]
float64 cycles_to_alert_limit_p50         # median [cycles]
float64 cycles_to_alert_limit_p95         # 95 % [cycles]
float64 cycles_to_intervention_limit_p05  # same for IL [cycles]
float64 cycles_to_intervention_limit_p50
float64 cycles_to_intervention_limit_p95
string date_alert_limit_p05               # ISO 8601 dates of the same quantiles (traffic rate and
string date_alert_limit_p50               # start date), "" when not reached or without a start date
string date_alert_limit_p95
string date_intervention_limit_p05
string date_intervention_limit_p50
string date_intervention_limit_p95
uint32 draws_reaching_intervention_limit  # ensemble members that reach IL (or will, on their trend) [-]
