// report.html from report.md: GitHub-flavoured Markdown (tables) rendered by
// Debian's libcmark-gfm, in a page with a style sheet and a check that every
// picture loaded (a line at the top of the page names any that did not).
#pragma once

#include <string>

namespace envrecon::eval {

// A whole HTML page: `title`, and the Markdown's body.
std::string MarkdownToHtmlPage(const std::string& markdown, const std::string& title);

}  // namespace envrecon::eval
