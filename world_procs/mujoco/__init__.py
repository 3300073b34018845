"""The MuJoCo robot worlds (arm1d, arm3d, handeye, visual_search), their models and machinery.

One module per task, each with its datasheet; beside them what they share: `model` (importing
MuJoCo, the bundled MJCF files under `models/`), `physics` (model and data, servos),
`servo_world` (the world a controller servos to a cell), `camera` (offscreen rendering),
`camera_sensors` (frames to retina sensors) and `bodies` (the robots' poses and shapes).
"""
