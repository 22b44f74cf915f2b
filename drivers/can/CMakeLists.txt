# sources of gantry_drivers for can/: the in-process medium (the shared frame and bus types are
# header-only).
target_sources(gantry_drivers PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/inprocess_bus.cpp)
