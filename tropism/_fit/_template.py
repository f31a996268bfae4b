"""The commented fit file ``tropism fit --example`` prints."""

__all__ = ["EXAMPLE"]

EXAMPLE = '''\
# A fit file for 'tropism fit FIT.toml [-o OUT] [--workers N] [--scheduler ADDR]'.
# Paths are relative to this file. Every key below is optional unless marked required.
# 'data' is your measurements (format at the end). Real ones to try it on, in a clone of
# the project: validation/data/moore2013/mean.csv (root tip angles, degrees; fitted by
# validation/fit_roots.py with the scenario it builds there).

scenario = "fig9a-cucumber-control"   # required: a scenario file or a preset name
data = "angles.csv"                   # required: CSV with a header, see below
# name = "cucumber"                   # default: the scenario's name
# output = "runs/fit-cucumber"        # default: runs/fit-<name>; -o overrides it

[set]                                 # overrides applied before fitting, as --set
"rod.nodes" = 21                      # coarser than the preset: each model run is cheap
"time.dt" = 0.25
# time.end and time.output_every are set by the fit to land on the data times.

[observable]
kind = "tip_angle"        # | "tip" (columns x, y, z) | "shape" (points x, y, z at each t)
zero = [1.0, 0.0, 0.0]    # tip_angle: the direction of angle 0 ...
towards = [0.0, 1.0, 0.0] # ... and the one positive angles turn towards (up, here)
relative = false          # true: the model's change since t = 0 against the data less the
                          # mean of the rows at the first time (not for shapes)
time_scale = 1.0          # data time units per scenario time unit (data in min, model
                          # in h: 60)

[[param]]                 # one table per fitted scenario key (dotted, as --set)
key = "stimulus.0.C"
bounds = [0.001, 1.0]     # required
log = true                # fit log(C): for positive scale parameters
# start = 0.05            # default: the scenario's value if inside the bounds

[[param]]
key = "growth.autotropism"
bounds = [0.0, 1.0]
# Vector components are indexed: key = "rod.initial_curvature.1"; every stimulus has a
# "stimulus.N.latency" (a lag before it acts).

[options]
starts = 4                # optimisations: the start above plus Latin hypercube points
# sampler = "lhs"         # | "sobol": how the other starts are spread in the bounds
# seed = 0
# loss = "linear"         # | "soft_l1" | "huber" | "cauchy" | "arctan" (robust to outliers)
# f_scale = 1.0           # robust losses: the residual scale where they soften
# errors = "iid"          # | "ar1": inflate the uncertainty for serially correlated
#                         # residuals (effective sample size n (1 - rho)/(1 + rho))
# profile = true          # profile-likelihood intervals (false: Wald only, faster)
# profile_test = "f"      # | "lr" (F(1, n - p) cut-off: exact t for a linear model)
# confidence = 0.95
# corr_max = 0.99         # |correlation| above which a pair is flagged non-identifiable
# max_nfev = 200          # most model runs per start
# series = ["A", "B"]     # fit only these series of the data
# band = true             # the model's 95% band in fit.png (one more run per parameter)

# The data file: a header, then one row per observation.
#   t,value[,sigma][,series]        kind = "tip_angle" (degrees)
#   t,x,y,z[,sigma][,series]        kind = "tip" or "shape"
# sigma: the standard error of the row (weights; the noise is then taken as known);
# series: a label, each series fitted on its own (in parallel with --workers);
# a t may repeat (replicates; for shapes: the points digitised at that time).
'''
