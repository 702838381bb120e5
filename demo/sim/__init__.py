"""The simulation: MuJoCo at 1 ms with the controller every tick, the thread the web page
drives, its commands, snapshots, recorded series and injected faults."""
