add_library(gantry_core_testing STATIC dense_oracle.cpp)
target_include_directories(gantry_core_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gantry_core_testing PUBLIC gantry_core)

gantry_test(interpolation_property_test interpolation_property_test.cpp)
target_link_libraries(interpolation_property_test PRIVATE gantry_core_testing)

gantry_test(paper_maps_test paper_maps_test.cpp)
target_link_libraries(paper_maps_test PRIVATE gantry_core_testing)

gantry_test(invariance_test invariance_test.cpp)
target_link_libraries(invariance_test PRIVATE gantry_core)
gantry_test(interpolation_errors_test interpolation_errors_test.cpp)
target_link_libraries(interpolation_errors_test PRIVATE gantry_core)
gantry_test(polynomial_test polynomial_test.cpp)
target_link_libraries(polynomial_test PRIVATE gantry_core)
gantry_test(sampling_metrics_test sampling_metrics_test.cpp)
target_link_libraries(sampling_metrics_test PRIVATE gantry_core gantry_alloc_counter)
# The written-out band LU against LAPACK's, bit for bit (the test links LAPACK; core does not).
gantry_test(band_lu_test band_lu_test.cpp)
target_link_libraries(band_lu_test PRIVATE gantry_core ${LAPACK_LIBRARIES})
target_include_directories(band_lu_test PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
gantry_test(csv_test csv_test.cpp)
target_link_libraries(csv_test PRIVATE gantry_core)
