# The layout's rule (docs/architecture.md), checked without building anything: every #include
# points to a lower layer (scripts/check-layers.py, also run by .ci/run before the build), the
# checker fails on wrong includes planted in copies of the tree (its own test), and the
# committed module graph is what CMake's link graph generates (scripts/module-graph.py).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME check_layers COMMAND Python3::Interpreter ${CMAKE_SOURCE_DIR}/scripts/check-layers.py
                                   --root ${CMAKE_SOURCE_DIR})
add_test(NAME check_layers_selftest
         COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/test_check_layers.py
                 ${CMAKE_SOURCE_DIR})
# Configures the tree again (tests and benchmarks off) into a scratch folder: ~10 s.
add_test(NAME module_graph_current
         COMMAND Python3::Interpreter ${CMAKE_SOURCE_DIR}/scripts/module-graph.py --check
                 --scratch ${CMAKE_CURRENT_BINARY_DIR}/module-graph)
set_tests_properties(check_layers check_layers_selftest module_graph_current
                     PROPERTIES LABELS unit TIMEOUT 300)
