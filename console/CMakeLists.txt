# The operator console: HTTP server (cpp-httplib), live session, calibration, review and marker
# views, and the page's assets compiled in. The web assets are built here: npm ci installs the
# pinned front-end packages (package-lock.json) into the build folder, esbuild bundles the page,
# embed_assets.cmake turns the files into a C++ source.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)

set(web_src ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(web_bin ${CMAKE_CURRENT_BINARY_DIR}/web)
set(web_js api.js state.js main.js live.js review.js three_view.js calibration.js markers.js)
list(TRANSFORM web_js PREPEND ${web_src}/src/ OUTPUT_VARIABLE web_js_paths)

add_custom_command(
  OUTPUT ${web_bin}/node_modules/.package-lock.json
  COMMAND ${CMAKE_COMMAND} -E make_directory ${web_bin}
  COMMAND ${CMAKE_COMMAND} -E copy ${web_src}/package.json ${web_src}/package-lock.json ${web_bin}
  COMMAND ${MVCAP_NPM} ci --no-audit --no-fund --loglevel=error
  WORKING_DIRECTORY ${web_bin}
  DEPENDS ${web_src}/package.json ${web_src}/package-lock.json
  COMMENT "console: npm ci (pinned front-end packages)"
  VERBATIM)
add_custom_command(
  OUTPUT ${web_bin}/dist/app.js
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${web_src}/src ${web_bin}/src
  COMMAND ${web_bin}/node_modules/.bin/esbuild ${web_bin}/src/main.js --bundle --minify
          --format=esm --target=es2020 --log-level=warning --outfile=${web_bin}/dist/app.js
  WORKING_DIRECTORY ${web_bin}
  DEPENDS ${web_bin}/node_modules/.package-lock.json ${web_js_paths}
  COMMENT "console: esbuild bundle"
  VERBATIM)
set(assets "/index.html=${web_src}/index.html|/assets/style.css=${web_src}/style.css|/assets/app.js=${web_bin}/dist/app.js")
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/embedded_assets.cc
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/embedded_assets.cc "-DFILES=${assets}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  DEPENDS ${web_bin}/dist/app.js ${web_src}/index.html ${web_src}/style.css
          ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  COMMENT "console: embedding the page's assets"
  VERBATIM)

mvcap_add_library(NAME console
  SRCS access_token.cc served_folders.cc request_guard.cc http_util.cc live_source.cc
       live_session.cc live_routes.cc mesh_wire.cc review_session.cc review_routes.cc
       calibration_monitor.cc calibration_routes.cc marker_editor.cc marker_routes.cc
       console_server.cc
       ${CMAKE_CURRENT_BINARY_DIR}/embedded_assets.cc
  PUBLIC_LINK mvcap::capture nlohmann_json::nlohmann_json
  PRIVATE_LINK PkgConfig::HTTPLIB mvcap::calibration mvcap::deform opencv_imgproc opencv_imgcodecs
               opencv_videoio opencv_calib3d spdlog::spdlog
               Threads::Threads)
# Where the Playwright tests find playwright-core.
set(MVCAP_CONSOLE_NODE_MODULES ${web_bin}/node_modules CACHE INTERNAL "")
