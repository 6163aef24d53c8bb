"""Camera backends: ``sim`` (the simulated rig, always available) and ``ximea`` (needs xiapipy)."""
