"""MCAP recorder, reader, replay and Rerun conversion; filled by the recorder issue."""
