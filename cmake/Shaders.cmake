# Compiles each GLSL compute shader to SPIR-V, validates it with spirv-val, and embeds the
# words in the binary, so nothing is read from the source tree at run time.
#   dytanvo_add_shaders(TARGET name SOURCES a.comp b.comp ... INCLUDES common.glsl ...)
# produces a static library `name`; `dytanvo::shaders::find("a")` returns the words of a.comp, and
# `find("a_fp16")` those of a.comp compiled with DYTANVO_FP16 (fp16 storage, see shaders/storage.glsl).
# Shaders also listed in SHUFFLE_VARIANTS get `a_shuffle` and `a_shuffle_fp16`, compiled with
# DYTANVO_SUBGROUP_SHUFFLE: their SPIR-V declares the subgroup-shuffle capability, which only
# devices that support it may load, so the plain variants stay free of it.
# Shaders listed in F6_VARIANTS get `a_f6` and `a_f6_fp16`, compiled with DYTANVO_WINOGRAD_F6:
# the Winograd transforms for F(6x6,3x3), whose 8x8 tiles would otherwise enlarge the arrays and
# code of the smaller tiles' variants.
# Shaders listed in WIDE_VARIANTS get a `_wide` twin of each fp32 variant (`a_wide`, `a_f6_wide`,
# `a_shuffle_wide`), compiled with DYTANVO_WIDE_STORES: they store pairs of floats as 64-bit integers, so their
# SPIR-V declares the Int64 capability, which only devices with shaderInt64 may load.
function(dytanvo_add_shaders)
  cmake_parse_arguments(ARG "" "TARGET" "SOURCES;INCLUDES;SHUFFLE_VARIANTS;F6_VARIANTS;WIDE_VARIANTS" ${ARGN})
  set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/spirv)
  file(MAKE_DIRECTORY ${gen_dir})
  set(glslang_flags -V --target-env vulkan1.1 -Os -I${CMAKE_CURRENT_SOURCE_DIR})
  set(sources)
  set(decls "")
  set(rows "")
  foreach(src ${ARG_SOURCES})
    get_filename_component(base ${src} NAME_WE)
    # Two variants per shader: fp32 storage (`name`) and fp16 storage (`name_fp16`); two more
    # with subgroup shuffles where asked for.
    set(variants "" "_fp16")
    if(src IN_LIST ARG_SHUFFLE_VARIANTS)
      list(APPEND variants "_shuffle" "_shuffle_fp16")
    endif()
    if(src IN_LIST ARG_F6_VARIANTS)
      list(APPEND variants "_f6" "_f6_fp16")
    endif()
    if(src IN_LIST ARG_WIDE_VARIANTS)
      set(wide_variants)
      foreach(v IN LISTS variants)  # the plain variant is the empty string: not a list of its own
        if(NOT v MATCHES "_fp16$")
          list(APPEND wide_variants "${v}_wide")
        endif()
      endforeach()
      list(APPEND variants ${wide_variants})
    endif()
    foreach(variant IN LISTS variants)
      set(name ${base}${variant})
      set(defines)
      if(variant MATCHES "_fp16$")
        list(APPEND defines -DDYTANVO_FP16)
      endif()
      if(variant MATCHES "^_shuffle")
        list(APPEND defines -DDYTANVO_SUBGROUP_SHUFFLE)
      endif()
      if(variant MATCHES "^_f6")
        list(APPEND defines -DDYTANVO_WINOGRAD_F6)
      endif()
      if(variant MATCHES "_wide$")
        list(APPEND defines -DDYTANVO_WIDE_STORES)
      endif()
      set(spv ${gen_dir}/${name}.spv)
      set(words ${gen_dir}/${name}.spv.inc)
      add_custom_command(
        OUTPUT ${words}
        COMMAND ${GLSLANG_VALIDATOR} ${glslang_flags} ${defines} -o ${spv} ${CMAKE_CURRENT_SOURCE_DIR}/${src}
        COMMAND ${SPIRV_VAL} --target-env vulkan1.1 ${spv}
        COMMAND ${GLSLANG_VALIDATOR} ${glslang_flags} ${defines} --vn spv_${name} -o ${words} ${CMAKE_CURRENT_SOURCE_DIR}/${src}
        DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${src} ${ARG_INCLUDES}
        COMMENT "SPIR-V ${name}"
        VERBATIM)
      set(cpp ${gen_dir}/${name}.spv.cpp)
      file(CONFIGURE OUTPUT ${cpp} CONTENT
"#include <cstddef>\n#include <cstdint>\nnamespace dytanvo::shaders {\n#include \"${name}.spv.inc\"\nextern const uint32_t* const spv_${name}_ptr = spv_${name};\nextern const size_t spv_${name}_words = sizeof(spv_${name}) / sizeof(uint32_t);\n}  // namespace dytanvo::shaders\n")
      set_source_files_properties(${cpp} PROPERTIES OBJECT_DEPENDS ${words})
      list(APPEND sources ${cpp})
      string(APPEND decls "extern const uint32_t* const spv_${name}_ptr;\nextern const size_t spv_${name}_words;\n")
      string(APPEND rows "      {\"${name}\", {spv_${name}_ptr, spv_${name}_words}},\n")
    endforeach()
  endforeach()
  set(registry ${gen_dir}/registry.cpp)
  file(CONFIGURE OUTPUT ${registry} CONTENT
"#include \"runtime/shader_registry.h\"\n#include <utility>\nnamespace dytanvo::shaders {\n${decls}\nstd::span<const uint32_t> find(std::string_view name) {\n  static const std::pair<std::string_view, std::span<const uint32_t>> table[] = {\n${rows}  };\n  for (const auto& [n, words] : table)\n    if (n == name) return words;\n  return {};\n}\n}  // namespace dytanvo::shaders\n")
  add_library(${ARG_TARGET} STATIC ${sources} ${registry})
  target_include_directories(${ARG_TARGET} PUBLIC ${PROJECT_SOURCE_DIR} PRIVATE ${gen_dir})
endfunction()
