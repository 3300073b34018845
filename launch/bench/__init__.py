"""The benchmarks and the GIF renderer: `becca bench loop|agent|suite|world|features|record`, `becca render`.

They sit on top of everything, as `launch/` does: they step tasks in-process through the one loop
(`world_procs.inprocess`), build agents through the one factory (`agent_proc.agents.make_agent`)
and run processes under the supervisor. `camera` and `pingpong` are processes they spawn.
"""
