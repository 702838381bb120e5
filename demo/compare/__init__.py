"""Two runs of one scenario side by side: robot A and robot B differing in the settings the user
picks (`dcm-stepping compare`, the page's twin view)."""
