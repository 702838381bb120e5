"""Recordings that play without Python: a run's 3D scene saved as one self-contained HTML page
(viser's scene serializer and its bundled client), with a play / pause / scrub bar."""
