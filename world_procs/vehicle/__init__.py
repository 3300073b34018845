"""The quadcopter on its grid: quad3d in MuJoCo, its real-vehicle twin mavlink3d over MAVLink, what they share (`quad_grid`), the clocked world a vehicle is (`clocked`)."""
