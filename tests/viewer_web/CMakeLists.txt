# motiond's viewer page in a real browser: Debian's chromium (headless, WebGL on SwiftShader)
# driven by playwright-core from npm (`npm ci` from the committed lockfile into the build tree).
# Skipped (77) only when chromium or node/npm is missing.
if(ANIM_BUILD_TESTS)
  add_test(NAME viewer_page
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_viewer_page.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
  set_tests_properties(viewer_page PROPERTIES LABELS integration TIMEOUT 240 SKIP_RETURN_CODE 77)
endif()
