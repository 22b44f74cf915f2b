# sources of gantry_drivers for can/
