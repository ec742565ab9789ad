"""The benchmark wing: what only benchmarks use, above the policy, the planner and the simulator.

Shared by every benchmark: `stages` (resumable stages with progress), `commands` (LeRobot's CLIs
run with their logs), `training` (``lerobot-train`` with resume and structured metrics), `budget`
(a baseline's steps for a wall-clock budget) and `report` (results files and tables). Each
benchmark has its own subpackage: `tabletop` (a0_tabletop's closed loop and the datasets only it
writes).
"""
