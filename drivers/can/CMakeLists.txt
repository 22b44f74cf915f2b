# gantry_can: the CAN medium. Frames, the Bus interface and the frame sinks are header-only; the
# in-process bus (several nodes in one process) and the candump-style frame text are compiled.
add_library(gantry_can STATIC frame_text.cpp inprocess_bus.cpp)
target_include_directories(gantry_can PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gantry_can PUBLIC Threads::Threads)
gantry_warnings(gantry_can)
