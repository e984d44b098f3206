"""Checks every link of the built documentation site (target/site): each local href and src
of every HTML page must name a file of the site, and each #fragment an id on the page it
names. mkdocs --strict checks the Markdown pages' links; this also covers what it does not
see (the notebooks' rendered cells, the theme's own links). External (http, https, mailto)
links are listed, not fetched (the suite runs offline): the site links only to the theme's
home page.

    python3 tools/check_site_links.py [target/site]
"""
from __future__ import annotations

import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit


class Page(HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.links: list[str] = []
        self.ids: set[str] = set()

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        for key in ("id", "name"):
            if attrs.get(key):
                self.ids.add(attrs[key])
        for key in ("href", "src"):
            if attrs.get(key) and not (tag == "link" and attrs.get("rel") in ("preconnect", "dns-prefetch")):
                self.links.append(attrs[key])


def parse(path: Path) -> Page:
    page = Page()
    page.feed(path.read_text(encoding="utf-8", errors="replace"))
    return page


def main(argv: list[str]) -> int:
    site = Path(argv[1] if len(argv) > 1 else "target/site").resolve()
    pages = {p: parse(p) for p in site.rglob("*.html")}
    if not pages:
        print(f"{site}: no HTML pages (build the site first: bash tools/docs.sh)")
        return 1
    broken, external, checked = [], set(), 0
    for path, page in pages.items():
        for link in page.links:
            parts = urlsplit(link)
            if parts.scheme in ("http", "https", "mailto") or link.startswith("//"):
                external.add(link)
                continue
            if parts.scheme in ("data", "javascript") or not (parts.path or parts.fragment):
                continue
            checked += 1
            if parts.path.startswith("/"):  # the site's root (404.html is served from any depth)
                target = (site / unquote(parts.path).lstrip("/")).resolve()
            else:
                target = (path.parent / unquote(parts.path)).resolve() if parts.path else path
            if target.is_dir():
                target = target / "index.html"
            if not target.is_file() or site not in target.parents and target != site:
                broken.append(f"{path.relative_to(site)}: {link} (no file {target})")
                continue
            if parts.fragment and target.suffix == ".html":
                ids = pages[target].ids if target in pages else parse(target).ids
                if unquote(parts.fragment) not in ids:
                    broken.append(f"{path.relative_to(site)}: {link} (no id {parts.fragment!r} on {target.relative_to(site)})")
    for line in broken:
        print("broken link:", line)
    print(f"{len(pages)} pages, {checked} local links checked, {len(broken)} broken; "
          f"{len(external)} external links not fetched" + (": " + ", ".join(sorted(external)) if external else ""))
    return 1 if broken else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
