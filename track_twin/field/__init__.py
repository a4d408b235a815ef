"""Field measurements: track-geometry surveys, wayside sensors, train events, synthetic runs.

What the track actually did comes in here: surveys read from an inspection car's or trolley's
export into the project's survey form (:mod:`.survey`), registered against each other on the
line's chainage, wayside sensor records and train events (the real traffic: one axle passage is
one load cycle), and synthetic measured runs made from a hidden "truth" scenario to test the
twin's replay and calibration against a known answer.

Positions are chainages along the line in metres (``chainage_m``, ascending); levels are in
metres, positive up, as :class:`track_twin.core.profile.Profile` has them.

May import: the standard library, numpy, scipy (not ``scipy.signal`` on the import and
registration paths, which must start fast) and :mod:`track_twin.core`.  Never rclpy, message
packages, mcap or matplotlib (a test holds this), so it runs anywhere.
"""
