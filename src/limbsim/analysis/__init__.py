"""Analysis of results: pendulum-test metrics, parameter fits, the symbolic derivation and the matrix form."""
