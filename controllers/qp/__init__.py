"""The strict-priority cascade of QPs (Sec. IV): equality and inequality tasks by level, each
level solved in the null space of the levels above it."""
