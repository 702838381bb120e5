"""Everything around the controller: the MuJoCo simulation loop (`sim`), the web page (`web`),
the paper's experiments headless (`experiments`, `push_sweep`) and the command line (`cli`)."""
