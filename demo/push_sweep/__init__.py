"""The push-recovery map: pushes by direction and moment, bisected, on all cores or Dask."""
