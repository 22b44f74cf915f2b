# sources of gantry_drivers for socketcan/
