"""The MuJoCo robot worlds (arm1d, arm3d, handeye, visual_search), their MJCF `models/`, physics, servo, camera and body machinery."""
