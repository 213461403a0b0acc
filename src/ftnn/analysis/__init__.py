"""Analysis and reporting of finished runs: performance indices (:mod:`.metrics`), the printed
and written tables (:mod:`.tables`), figures (:mod:`.plotting`), a run's output folder
(:mod:`.report`), task-space results (:mod:`.task_report`) and comparisons of runs
(:mod:`.comparison`).

Owns: everything computed from a :class:`ftnn.simulation.SimulationResult` after the run. Pure
functions of results; nothing here steps a plant. May import: simulation, scenario (a table
names a scenario's settings) and below; never the viewer, the paper, sweeps or the CLI.
"""
