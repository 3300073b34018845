"""A process of a launch file that joins the run and exits with code 3 once the run stops.

It stands for a user's own process that fails at its end, after the last step (a file not
finished, a resource freed badly): `test_unclean_exit.py` runs it as `python -m exits_late`.
"""

from __future__ import annotations

import sys

import tyro

from runtime.node import Node, NodeConfig, configure_logging

NAME = "exits_late"
"""Its process name: the launch file's table must be [process.exits_late]."""
EXIT_CODE = 3
"""Neither 0 nor 1 (a node's own failure), so the summary's code is seen to be this one's."""


def main(argv: list[str] | None = None) -> int:
    """Entry point: waits for the run's stop like any process, then exits EXIT_CODE."""
    cfg = tyro.cli(NodeConfig, args=argv)
    log = configure_logging(NAME, cfg.log_level)
    with Node(NAME, cfg) as node:
        node.follow_control()
        node.announce()
        node.run_forever()
    log.error("failing at exit on purpose, with code %d", EXIT_CODE)
    return EXIT_CODE


if __name__ == "__main__":
    sys.exit(main())
