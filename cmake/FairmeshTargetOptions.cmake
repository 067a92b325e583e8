# Per-target build settings (no global flags): warnings and sanitizers.
function(fairmesh_target_options target)
  target_compile_features(${target} PUBLIC cxx_std_20)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    # -Wmissing-field-initializers is off: GCC 12 flags designated initialisers
    # that leave members at their defaults, which is the intended call-site style
    # for fairmesh's options structs.
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-missing-field-initializers
      $<$<BOOL:${FAIRMESH_WERROR}>:-Werror>)
    # GCC 12 reports -Wrestrict false positives inside libstdc++'s std::string
    # concatenation at -O2/-O3 (GCC bug 105329); the warning is unreliable there.
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
      target_compile_options(${target} PRIVATE -Wno-restrict)
    endif()
    if(FAIRMESH_BUILD_FUZZERS)
      # Coverage instrumentation for libFuzzer on everything, sanitizers too;
      # the fuzz binaries add -fsanitize=fuzzer (libFuzzer's main) at link time.
      target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link,address,undefined
        -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
      target_link_options(${target} PRIVATE -fsanitize=address,undefined)
    elseif(FAIRMESH_TSAN)
      target_compile_options(${target} PRIVATE -fsanitize=thread -fno-omit-frame-pointer)
      target_link_options(${target} PRIVATE -fsanitize=thread)
    elseif(FAIRMESH_SANITIZE)
      target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer
        -fno-sanitize-recover=undefined)
      target_link_options(${target} PRIVATE -fsanitize=address,undefined)
    endif()
  endif()
endfunction()
