"""MCAP recorder, log reader and repair, replay onto the bus, and conversion to Rerun.

Modules: `node` (the recorder process), `writer` (MCAP writing, splits, sequence checks),
`reader` (damage-tolerant reading, `info`, `repair`), `replay` (onto Zenoh), `rerun_export`
(to .rrd, or a viewer), `rerun_bodies` (the world's scene as Rerun entities), `rerun_node`
(the live viewer process), `rerun_serve` and `rerun_page` (the served web viewer),
`rerun_blueprint` (the layout), `commands` (`becca log ...`, `becca replay`). `becca bench
record` is in `launch/bench/record.py`. Nothing heavy is imported here, and nothing of the
worlds anywhere: the robot is drawn from the scene its world published (`schemas.scene`).
"""
