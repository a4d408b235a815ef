"""Studies assembled from a config: scenario, prediction, speed sweep, outputs, figures, benchmarks.

This layer turns a YAML configuration (:mod:`.config`) into the physics objects of
:mod:`track_twin.core` and runs them: one passage (:mod:`.assemble`), the long-term prediction
(:mod:`.prediction`), the speed sweep (:mod:`.speed_sweep`); it writes their results
(:mod:`.outputs`) and draws them (:mod:`.prediction_figures`, matplotlib, imported only by the
functions that draw).  The CLI verbs and the ROS nodes both build their work here, so the offline
run and the ROS graph compute the same numbers from the same config.

May import: the standard library, numpy, scipy, PyYAML, matplotlib (figures only), and the
packages below it — :mod:`track_twin.core` and the measurement / calibration / asset layers.
Never rclpy, message packages or mcap (a test holds this).
"""
