# The fairmesh command-line tool. CLI11 is used in main.cpp only (it is costly
# to compile); each subcommand lives in its own cmd_*.cpp.
add_executable(fairmesh_cli
  fairmesh/main.cpp
  fairmesh/cmd_compare.cpp
  fairmesh/cmd_convert.cpp
  fairmesh/cmd_denoise.cpp
  fairmesh/cmd_fit.cpp
  fairmesh/cmd_improve.cpp
  fairmesh/cmd_info.cpp
  fairmesh/cmd_noise.cpp
  fairmesh/cmd_run.cpp
  fairmesh/cmd_simplify.cpp
  fairmesh/cmd_stages.cpp
  fairmesh/cmd_subdivide.cpp
  fairmesh/common.cpp
  fairmesh/heatmap.cpp
  fairmesh/mesh_comparison.cpp
  fairmesh/progress_display.cpp
  fairmesh/report_html.cpp
  fairmesh/stage_command.cpp
  fairmesh/stage_flags.cpp
  fairmesh/svg_chart.cpp
)
set_target_properties(fairmesh_cli PROPERTIES OUTPUT_NAME fairmesh)
fairmesh_target_options(fairmesh_cli)
target_include_directories(fairmesh_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/fairmesh ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fairmesh_cli PRIVATE fairmesh::fairmesh fairmesh::eval CLI11::CLI11 nlohmann_json::nlohmann_json)
# CLI11 is header-only and slow to compile: share one precompiled header.
target_precompile_headers(fairmesh_cli PRIVATE <CLI/CLI.hpp>)
install(TARGETS fairmesh_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(FAIRMESH_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
