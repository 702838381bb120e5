"""The QP solvers of one cascade level: OSQP (default), DAQP and ProxSuite (extra `qp`)."""
