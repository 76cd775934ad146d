"""Controllers: the interface every controller meets, the reference trajectories, the
walking controller's config, the one online gait-event detector, the CA walking controller."""
