"""Rewind: the recent past of a simulation kept, to look at again and to run on from."""
