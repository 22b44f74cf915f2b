# gantryctl (the command-line client) and gantryd (the daemon).
add_subdirectory(gantryctl)
