"""MCAP recorder, log reader and repair, replay onto the bus, and conversion to Rerun.

Modules: `node` (the recorder process), `writer` (MCAP writing, splits, sequence checks),
`reader` (damage-tolerant reading, `info`, `repair`), `replay` (onto Zenoh), `rerun_export`
(to .rrd), `commands` (`becca log ...`, `becca replay`). `becca bench record` is in
`launch/bench/record.py`. Nothing heavy is imported here.
"""
