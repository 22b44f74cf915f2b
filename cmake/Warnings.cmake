# Warnings for every target of the project (third-party headers come in as SYSTEM and stay quiet).
function(gantry_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow)
endfunction()
