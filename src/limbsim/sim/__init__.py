"""The simulation layer: solvers, single runs, batches and their results."""
