"""The world side's process entry points: world (lockstep), vehicle_world (a vehicle, by the clock), preprocess, reward, and the pacer of a paced world."""
