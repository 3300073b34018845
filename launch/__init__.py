"""The roof: the `becca` command line, launch files, the supervisor and machine launchers, certificates, router, status, benchmarks."""
