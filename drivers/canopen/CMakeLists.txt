# sources of gantry_drivers for canopen/
