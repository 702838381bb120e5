"""The paper's experiments headless (scenarios, figures, metrics) and the runs beyond them:
benchmarks, the soak, the passive robot's step-time sweep and Fig. 5a experiments."""
