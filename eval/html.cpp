#include "eval/html.h"

#include <cmark-gfm-core-extensions.h>
#include <cmark-gfm-extension_api.h>
#include <cmark-gfm.h>

#include <cstdlib>
#include <memory>
#include <stdexcept>

namespace envrecon::eval {

namespace {

std::string Escape(const std::string& s) {
  std::string o;
  for (char c : s) o += c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '&' ? "&amp;" : c == '"' ? "&quot;" : std::string(1, c);
  return o;
}

}  // namespace

std::string MarkdownToHtmlPage(const std::string& markdown, const std::string& title) {
  cmark_gfm_core_extensions_ensure_registered();
  std::unique_ptr<cmark_parser, void (*)(cmark_parser*)> parser(cmark_parser_new(CMARK_OPT_DEFAULT), cmark_parser_free);
  if (!parser) throw std::runtime_error("cmark-gfm: cannot make a parser");
  for (const char* name : {"table", "strikethrough", "autolink"}) {
    cmark_syntax_extension* ext = cmark_find_syntax_extension(name);
    if (!ext) throw std::runtime_error(std::string("cmark-gfm: no '") + name + "' extension");
    cmark_parser_attach_syntax_extension(parser.get(), ext);
  }
  cmark_parser_feed(parser.get(), markdown.data(), markdown.size());
  std::unique_ptr<cmark_node, void (*)(cmark_node*)> doc(cmark_parser_finish(parser.get()), cmark_node_free);
  char* body = cmark_render_html(doc.get(), CMARK_OPT_DEFAULT, cmark_parser_get_syntax_extensions(parser.get()));
  std::string html(body);
  std::free(body);
  // The page marks itself when every picture has loaded (data-images on
  // <body>: "loaded/total"), and names the ones that did not.
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + Escape(title) +
         "</title>\n<style>body{font-family:sans-serif;max-width:1250px;margin:1em auto;padding:0 1em;line-height:1.4}"
         "table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:2px 8px}th{background:#f3f3f3}"
         "img{max-width:100%;height:auto;border:1px solid #ddd}code{background:#f6f6f6}#broken{color:#b00;font-weight:bold}</style>\n"
         "<script>window.addEventListener('load',function(){var im=document.images,ok=0,bad=[];"
         "for(var i=0;i<im.length;i++){if(im[i].complete&&im[i].naturalWidth>0)ok++;else bad.push(im[i].getAttribute('src'));}"
         "document.body.setAttribute('data-images',ok+'/'+im.length);"
         "if(bad.length){var p=document.createElement('p');p.id='broken';p.textContent='Pictures that did not load: '+bad.join(', ');"
         "document.body.insertBefore(p,document.body.firstChild);}});</script>\n</head><body>\n" +
         html + "</body></html>\n";
}

}  // namespace envrecon::eval
