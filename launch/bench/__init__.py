"""The benchmarks (`becca bench ...`) and the GIF renderer (`becca render`), with the processes they spawn (camera, pingpong)."""
