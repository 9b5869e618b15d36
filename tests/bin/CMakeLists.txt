splam_add_test(splam_cli_test SOURCES splam_cli_test.cc LIBS splam::datasets)
target_compile_definitions(splam_cli_test PRIVATE SPLAM_CLI="$<TARGET_FILE:splam>")
add_dependencies(splam_cli_test splam)
