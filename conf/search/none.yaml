# Search beyond the grid (sweep/run/search/): `search=tpe|cmaes|random` runs an Optuna study over search.space
# instead of the grid's cells. none (the default): no study, the grid runs. The sampler files start from this one.
name: none
# Config keys to search, nested as in grid.axes: {low: .., high: .., log: ..} (a range; log: sampled on a log
# scale, low > 0; an int key gives whole numbers) or a list of choices. Default: the grid=gains ranges.
space:
  cpg:
    omega_stance: {low: 2.0, high: 4.5, log: false}
    omega_swing: {low: 2.0, high: 4.5, log: false}
  mapping:
    hip_range: {low: 0.15, high: 0.35, log: false}
    knee_range: {low: 0.6, high: 1.4, log: false}
budget: 60        # trials of the study, each a point of the space run with `seeds` seeds; resume= continues to it
seed: 0           # the sampler's seed: the same config, seed and batch propose the same points
batch: null       # points proposed at once (their trials run in parallel); null = n_jobs (all cores for -1)
# speed: maximise the mean speed_bls over the seeds; a point where a seed fell, or whose means break the
#        stability limits (stability.*, as make best), is a failure, told to the sampler as -1 BL/s; one with a
#        seed outside the robot's envelope (robot.feasibility) too, less its violation (search=tpe: also as
#        Optuna's constraint; search=cmaes|random rank by that penalty alone).
# cot:   minimise the mean cost_of_transport among stable points at >= speed_floor_bls (failures told as 100).
objective: speed
speed_floor_bls: 2.0   # BL/s, objective=cot only
