# gantryctl (client) and, later, gantryd (daemon).
