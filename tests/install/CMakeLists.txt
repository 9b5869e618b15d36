# Installs the built tree into a scratch prefix, then configures, builds and
# runs examples/embed against it with find_package(splam): the README's
# "embed splam in your stack" example, proven on every test run.
add_test(NAME install_consumer_test
  COMMAND ${CMAKE_COMMAND}
    -DBINARY_DIR=${PROJECT_BINARY_DIR}
    -DEXAMPLE_DIR=${PROJECT_SOURCE_DIR}/examples/embed
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer_test.cmake)
set_tests_properties(install_consumer_test PROPERTIES TIMEOUT 600)
