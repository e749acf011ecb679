"""The vehicle as a model: its config (DuckConfig), the per-vehicle parameter channel
and its randomization, the MuJoCo model built from them, the clearance the geometry
allows. The bottom layer: it imports nothing else of duck_env."""
