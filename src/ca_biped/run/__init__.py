"""Running a controller on a simulation: the one stepping loop and its observers, rollouts."""
