"""Skeletons of the paper's functions for students to write (see README.md in this folder).

The files are numbered in the order of the paper; each is copied with
``dcm-stepping exercise new NAME`` and checked with ``dcm-stepping exercise check FILE``.
"""
