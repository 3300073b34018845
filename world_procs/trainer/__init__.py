"""The human trainer: a reward stage whose reward comes from a person's clicks on a web page.

`clicks` validates, rate-limits and fades the clicks; `script` replays a schedule of them (a
scripted stand-in for a person); `source` adds them to the world's reward; `web` and `server`
serve the page; `node` is the process (`python -m world_procs.trainer.node`).
"""
