"""The quadcopter on its grid: quad3d simulated in MuJoCo, and its twin mavlink3d, a real vehicle.

`quad_grid` is what the twins share (grid, ENU/NED frames, sensors, actions, reward, oracle),
so a checkpoint trained on quad3d loads on mavlink3d; `realtime` is the world stepped by the
clock rather than in lockstep.
"""
