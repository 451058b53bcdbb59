# One .comp per kernel family; each host-side op lives in runtime/ops/<same name>.cpp.
file(GLOB shader_sources RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS *.comp)
file(GLOB shader_includes CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.glsl)
# conv2d's variants see conv2d.comp; the Winograd transforms' _f6 variants, winograd.cpp; _wide, storage.glsl.
dytanvo_add_shaders(TARGET dytanvo_shaders SOURCES ${shader_sources} INCLUDES ${shader_includes}
                    SHUFFLE_VARIANTS conv2d.comp F6_VARIANTS winograd_input.comp winograd_output.comp
                    WIDE_VARIANTS conv2d.comp correlation.comp correlation4d.comp displacement_conv.comp eltwise.comp resize.comp warp.comp winograd_input.comp winograd_output.comp)
