"""The web page: a viser server with the 3D scene, live plots, controls and the Learn tab."""
