"""The world side's process entry points: world (lockstep), realtime_world, preprocess, reward, and the pacer of a paced world."""
