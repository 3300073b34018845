"""The `becca` command line, launch files, the supervisor, Zenoh configuration and the node runtime."""
