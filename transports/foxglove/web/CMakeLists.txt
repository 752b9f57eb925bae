# viewer_web: motiond's viewer page, bundled at build time from the npm packages pinned in
# package-lock.json (`npm ci` into the build tree, esbuild from npm) into
# ${ANIM_VIEWER_WEB_DIR} = <build>/transports/foxglove/web/dist, which motiond serves by default
# ([viewer] web_root overrides it). Without node/npm the target is not created and motiond
# answers GET / with a message saying how to get the page. Nothing is written to the source
# tree (no node_modules, no bundle).
option(ANIM_BUILD_VIEWER_WEB "Build motiond's viewer page (needs node and npm)" ON)
find_program(ANIM_NODE node)
find_program(ANIM_NPM npm)
if(NOT ANIM_BUILD_VIEWER_WEB)
  message(STATUS "viewer page: off (ANIM_BUILD_VIEWER_WEB=OFF); motiond will say so on GET /")
  return()
endif()
if(NOT ANIM_NODE OR NOT ANIM_NPM)
  message(STATUS "viewer page: NOT built, node/npm not found (scripts/install-deps.sh installs "
                 "them); motiond will answer GET / with a message saying so")
  return()
endif()

set(_npm ${CMAKE_CURRENT_BINARY_DIR}/npm)
set(_dist ${CMAKE_CURRENT_BINARY_DIR}/dist)
set(ANIM_VIEWER_WEB_DIR ${_dist} PARENT_SCOPE)
# npm ci from the committed lockfile; redone when package.json or the lockfile change.
add_custom_command(
  OUTPUT ${_npm}/node_modules/.package-lock.json
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_npm}
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/package.json
          ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json ${_npm}/
  COMMAND ${ANIM_NPM} ci --prefix ${_npm} --no-audit --no-fund --loglevel=error
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/package.json ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
  COMMENT "viewer page: npm ci (three, @foxglove/ws-protocol, esbuild)"
  VERBATIM)
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.js)
# NODE_PATH lets esbuild resolve the packages in the build tree from the sources' folder. The
# .bin link is run directly: after esbuild's install script it is the native binary, before it
# a node script with a shebang.
add_custom_command(
  OUTPUT ${_dist}/assets/viewer.js ${_dist}/assets/viewer.css ${_dist}/index.html
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_dist}/assets
  COMMAND ${CMAKE_COMMAND} -E env NODE_PATH=${_npm}/node_modules
          ${_npm}/node_modules/.bin/esbuild
          ${CMAKE_CURRENT_SOURCE_DIR}/src/main.js --bundle --minify --format=esm --target=es2020
          --log-level=warning --outfile=${_dist}/assets/viewer.js
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/src/viewer.css ${_dist}/assets/
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/index.html ${_dist}/
  DEPENDS ${_npm}/node_modules/.package-lock.json ${_src} ${CMAKE_CURRENT_SOURCE_DIR}/src/viewer.css
          ${CMAKE_CURRENT_SOURCE_DIR}/index.html
  COMMENT "viewer page: esbuild bundle -> ${_dist}"
  VERBATIM)
add_custom_target(viewer_web ALL DEPENDS ${_dist}/assets/viewer.js ${_dist}/index.html)
message(STATUS "viewer page: built into ${_dist} (target viewer_web)")
