"""The bipeds: spec files (TOML) naming frames, joints and limits, and the MuJoCo and
Pinocchio models built from them (`load_robot`)."""
