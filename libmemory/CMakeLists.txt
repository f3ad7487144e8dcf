# libmemory: the engine (pom::memory). Pure C++ (Eigen, OpenCV, PCL, SQLite, yaml-cpp); no DDS.
# Beside it, as their own libraries: io/ (datasets and memory files, pom::io), eval/ (ground
# truth and metrics, pom::eval) and options/ (typed flags and YAML keys, pom::options).
add_subdirectory(options)

# zlib reads CLIP's gzip-compressed BPE merges file (clip_tokenizer.cpp).
find_package(ZLIB REQUIRED)

add_library(pom_memory STATIC
  src/box_segmentation.cpp
  src/camera.cpp
  src/clip_tokenizer.cpp
  src/config.cpp
  src/dedup.cpp
  src/detector.cpp
  src/drift.cpp
  src/dynamic_split.cpp
  src/surface_tracker.cpp
  src/feature.cpp
  src/frame.cpp
  src/geometry_detector.cpp
  src/image_encoder.cpp
  src/lifting.cpp
  src/limits.cpp
  src/matching.cpp
  src/memory.cpp
  src/memory_updater.cpp
  src/text_encoder.cpp
  src/tracks.cpp
  src/history.cpp
  src/merge.cpp
  src/object_entry.cpp
  src/object_store.cpp
  src/onnx_detector.cpp
  src/outlier_filter.cpp
  src/query_guard.cpp
  src/reid.cpp
  src/relations.cpp
  src/spatial.cpp
  src/spatial_index.cpp
  src/state_rules.cpp
  src/statement_cache.cpp
  src/store_codec.cpp
  src/store_load.cpp
  src/store_lock.cpp
  src/store_reader.cpp
  src/store_row.cpp
  src/store_schema.cpp
  src/up_axis.cpp
  src/visual.cpp
  src/vlm_state.cpp
)
add_library(pom::memory ALIAS pom_memory)
set_target_properties(pom_memory PROPERTIES EXPORT_NAME memory)
target_include_directories(pom_memory PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(pom_memory
  PUBLIC Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE pom_warnings pom_options ${PCL_LIBRARIES} yaml-cpp SQLite::SQLite3
          nlohmann_json::nlohmann_json Threads::Threads ZLIB::ZLIB)
# PCL headers stay private to the few translation units that need them.
target_include_directories(pom_memory SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(pom_memory PRIVATE ${PCL_DEFINITIONS})

add_subdirectory(io)
add_subdirectory(eval)
add_subdirectory(llm)
add_subdirectory(tools)
add_subdirectory(actions)
