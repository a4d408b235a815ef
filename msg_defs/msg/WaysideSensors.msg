# Samples of every wayside sensor during one train passage (one message per passage).
# All sensors of a passage share one acquisition clock: sample k of every sensor was taken at
# header.stamp + k / sample_rate_hz.  One message per passage (not per sensor) keeps the sensors
# of a passage on that common time base and together with the train that loaded them.
# Published reliable, volatile on /field/sensors.
# Samples are SI and follow the twin's signs: displacements positive DOWN, rail-seat load
# positive in compression, acceleration positive DOWN.

std_msgs/Header header      # stamp: time of the first sample (UTC); frame_id: "line"
uint32 passage              # index of the recorded passage in the run (0, 1, ...) [-]
float64 sample_rate_hz      # sampling rate [Hz], 1000 to 10000
uint32 n_samples            # samples per sensor [-]

string[] sensor_id          # id of each sensor, e.g. "S03"
float64[] chainage_m        # chainage of each sensor [m] (the sleeper or rail seat it sits on)
string[] quantity           # "sleeper_displacement", "rail_displacement", "rail_seat_load" or
                            # "acceleration" (vertical, of the sleeper), one per sensor
string[] unit               # SI unit of each sensor's samples: "m", "N" or "m/s^2"
float64[] samples           # row-major [sensor][sample], length n_sensors * n_samples, in `unit`;
                            # NaN = sample missing
