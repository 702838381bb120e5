"""The hierarchical inverse dynamics of Sec. IV: rank 0 (Eq. 9, 11), motion tasks (Eq. 10-16)
by priority, solved as a strict-priority QP cascade into joint torques."""
