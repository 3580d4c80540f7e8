"""The two-cable SpiRob as data and code: log-spiral geometry, kinematics, tendon routing, markers, command profiles, nominal mechanics."""
