#pragma once
// What fmloc serve embeds: the live page at GET / and the OpenAPI description at /v1/openapi.json.
#include <string_view>

namespace fmloc::serve {

// One HTML page with inline CSS and script, loading nothing but this server's /v1 routes: the
// floor plan (references coloured by room), each trajectory's path as /v1/events brings its
// frames, the current frame's thumbnail, room, objects and match, and a search box that rings on
// the plan the frames a question finds (GET /v1/search). Every text from the map or a request goes
// in through textContent, never as markup.
std::string_view page_html();

std::string_view openapi_json();

}  // namespace fmloc::serve
