"""Robot models generated to C (the Franka Panda of Simulation 2)."""
