"""The simulated walker: finding and varying the MJCF model, the one object that owns
``MjModel``/``MjData``, and the one fall check."""
