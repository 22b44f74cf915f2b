# gantry_sim (library) and gantry-sim (program): simulated CiA 402 drives.
