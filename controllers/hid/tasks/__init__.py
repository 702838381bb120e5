"""The motion tasks of the HID (Eq. 10-16), each an affine map A x = b in x = [q'', lambda]."""
