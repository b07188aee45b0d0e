"""Parameter sweeps and populations: many runs of one scenario, metrics to Parquet, resumable.

A sweep is a base scenario plus a grid and/or random draws over any scenario keys. Each run's
parameters and metrics (final state, pendulum metrics, peak torques, settle time, status) are
written to Parquet in chunks; each chunk file is written atomically (a temporary file, then
:func:`os.replace`), so an interrupted sweep resumes without redoing any finished chunk and loses
no row. By default the sweep runs in this process on all cores through
:class:`limbsim.sim.batch.Batch` (the single-run kernel, in parallel over variants); with a
``dask.distributed`` scheduler the chunks are tasks of the cluster and this process only writes
the files.

    limbsim sweep SPEC.toml --out DIR [--workers N | --scheduler tcp://HOST:PORT]

The SPEC format
---------------
A TOML file; every key is checked before any run, and a mistake is an
:class:`~limbsim.errors.InputError` naming the key (``grid.joints.knee.passive.c``,
``sample.subject.mass_kg.sd``, ``output.chunk_size``)::

    base = "knee-pendulum"          # a built-in scenario or a TOML path (relative to this file)
    description = "..."             # optional, one line
    set = ["simulation.duration_s=5"]   # optional key=value overrides of the base (as --set)
    seed = 1                        # integer >= 0 (default 0): the random draws' seed
    samples = 1000                  # number of random draws (needs [sample])

    [sample."subject.mass_kg"]      # one table per drawn key (quote the dotted key)
    dist = "normal"                 # normal: mean, sd, optional min and max (truncated normal)
    mean = 75.0
    sd = 12.0
    min = 45.0
    max = 120.0

    [sample."subject.height_m"]
    dist = "uniform"                # uniform: low, high; loguniform: low, high (> 0)
    low = 1.55
    high = 1.95

    [sample."subject.segments"]
    dist = "choice"                 # choice: values, optional weights (>= 0, not all 0)
    values = ["winter", "de-leva-male"]
    weights = [3, 1]

    [grid]                          # every combination of these lists (the last key fastest)
    "joints.knee.passive.c" = [0.2, 0.4, 0.8]

    [output]
    chunk_size = 10000              # runs per Parquet file (1 to 1,000,000)
    metrics = ["final_state", "pendulum", "peak_torques", "settle_time"]   # default: all that apply
    sample_interval_s = 0.01        # trajectories kept every 10 ms for the metrics
    settle_velocity_deg_s = 0.5     # settle threshold (default: the base's [simulation] values)
    settle_time_s = 0.5

Runs. With a grid of G points and ``samples = S`` there are G x S runs: every grid point is run
with the same S draws (common random numbers, so that grid points are compared on the same
population). Run ``r`` is grid point ``r // S`` and draw ``r % S``; without a grid there are S
runs, without samples G runs. ``[sample.<key>]`` tables may also be nested TOML tables
(``[sample.subject.mass_kg]``), and ``[grid]`` keys nested tables.

Random draws are reproducible and independent of the chunking, of the workers and of the other
keys: draw ``s`` of key ``k`` is the ``s``-th output of a PCG64 stream (O'Neill 2014, "PCG: a
family of simple fast space-efficient statistically good algorithms for random number
generation", HMC-CS-2014-0905) seeded with ``SeedSequence([seed, crc32(k)])`` (one 53-bit
uniform ``u`` per draw, reached by ``PCG64.advance``), mapped through the inverse CDF (Devroye
1986, Non-Uniform Random Variate Generation, sec. II.2): uniform ``low + u (high - low)``;
loguniform
``exp(ln low + u ln(high/low))``; truncated normal
``mean + sd Phi^-1(Phi(a) + u (Phi(b) - Phi(a)))`` with a, b the standardized min and max;
choice the value whose cumulative weight interval contains ``u``.

Checks before any run: unknown keys of the spec, empty or mixed-type grids, unknown
distributions and bad parameters, and every value a key takes (each grid value, each choice, and
the smallest and largest draw of every continuous key, found in one pass over the draws) put
into the base scenario and validated by :func:`limbsim.model.scenario.scenario_from_dict`, which names
the scenario key and its allowed range. ``model``, ``simulation.save_every`` and
``simulation.settle`` cannot be swept (the sweep sets the last two itself: trajectories are kept
every ``sample_interval_s`` and every run goes to the end).

How keys are run
----------------
Keys the batch kernel varies per variant -- ``subject.mass_kg``, ``subject.height_m``,
``initial.<joint>_deg``, ``initial.<joint>_vel_deg_s``, ``joints.<joint>.passive.{c, k1, k2, k3,
k4, phi1_deg, phi2_deg}`` and ``joints.<joint>.active.{kp, kd, offset_deg, amplitude_deg,
frequency_hz, phase_deg, torque_limit_n_m}``, any number of another joint term's table, and the
numbers of every muscle and its stimulation (the lone ``[muscle]`` and ``[stimulation]``:
``muscle.fmax_n``, ``stimulation.amplitude``, ...; ``[[muscles]]`` by index:
``muscles.1.fmax_n``, ``muscles.0.stimulation.onset_s``, ...: a population of FES protocols,
agonists and antagonists, in the vectorized lanes like the passive ones) -- go into one
:meth:`limbsim.sim.batch.Batch.run` call per chunk (split by a memory budget,
:data:`~limbsim.sweep.trajectories.MEMORY_BUDGET_BYTES`). Every other key (the segment table,
gravity, a muscle curve or profile, the integrator, ...) changes the model itself: a chunk's
runs are grouped by those keys' values and each group is one batch call.
Scenarios without a batch path (the adaptive integrators DOP853 / Radau / LSODA, the two-angle
``knee-spherical`` model) run one at a time through :func:`limbsim.sim.simulation.run`.
:meth:`SweepPlan.describe` says which path each key takes.

Metrics
-------
Computed across the whole batch from the saved (decimated) trajectories, never with a per-run
scipy call (see :func:`pendulum_metrics_batch` and :func:`settle_times` with numpy, and
:func:`limbsim.sim.batch.batch_torques` compiled). Columns of the Parquet files, in order: ``run``
(0 .. N-1), one column per swept key (named by the dotted key), ``status`` (``completed``,
``diverged``, ``singular``, ``invalid``), then

- ``final_state``: ``final_<joint>_deg``, ``final_<joint>_vel_deg_s`` (for a run that stopped
  early: the last good state);
- ``pendulum`` (the seated knee without a muscle): ``pendulum_<name>`` for the names of
  :data:`PENDULUM_COLUMNS`, by the code of :func:`limbsim.analysis.pendulum.pendulum_metrics`
  (:mod:`limbsim.analysis.pendulum_batch`) on the saved samples as they are (noise-free: not
  smoothed), with the model's exact velocity for the peak velocities;
- ``peak_torques``: ``peak_<joint>_<term>_torque_n_m`` = max over the saved samples of |tau| for
  the terms passive (elastic + damping), gravity, active (PD, when the scenario has one),
  coupled (Riener & Edrich), muscle (when present) and net (their sum);
- ``settle_time``: ``settle_time_s``, the first saved time after which every joint speed stays
  below ``settle_velocity_deg_s`` to the end of the run, provided at least ``settle_time_s``
  remains (else NaN: not settled within the run).

Every metric is float64 and NaN where it is undefined (no flexion peak, fewer than two peaks for
a period) or the run did not complete.

Files: ``DIR/sweep.json`` (the spec, its digest, the number of runs and chunks, the columns),
``DIR/runs/part-NNNNNN.parquet`` (one per chunk); read them back with :func:`read_sweep`.

Modules, in the order the data flows: :mod:`~limbsim.sweep.spec` (the TOML spec, checked, as a
:class:`~limbsim.sweep.plan.SweepPlan`), :mod:`~limbsim.sweep.plan` (runs -> parameters, columns)
with :mod:`~limbsim.sweep.distributions` (the random draws), :mod:`~limbsim.sweep.compute` (one
chunk: :mod:`~limbsim.sweep.trajectories` then :mod:`~limbsim.sweep.metrics`),
:mod:`~limbsim.sweep.storage` (the manifest and the Parquet part files), :mod:`~limbsim.sweep.run`
(resuming, progress with :mod:`~limbsim.progress`, the command) and
:mod:`~limbsim.sweep.cluster` (dask.distributed).
"""

from limbsim.analysis.pendulum_batch import PENDULUM_COLUMNS, pendulum_metrics_batch
from limbsim.progress import Progress
from limbsim.sweep.compute import compute_chunk
from limbsim.sweep.distributions import Distribution
from limbsim.sweep.metrics import METRICS, settle_times
from limbsim.sweep.plan import SweepPlan
from limbsim.sweep.run import SweepReport, run_sweep
from limbsim.sweep.spec import load_spec
from limbsim.sweep.storage import part_path, read_sweep
from limbsim.sweep.trajectories import Trajectories

__all__ = ["Distribution", "METRICS", "PENDULUM_COLUMNS", "Progress", "SweepPlan", "SweepReport",
           "Trajectories", "compute_chunk", "load_spec", "part_path",
           "pendulum_metrics_batch", "read_sweep", "run_sweep", "settle_times"]
