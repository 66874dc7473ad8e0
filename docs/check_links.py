"""Check the internal links of the built site: every local href/src resolves, and so does its #anchor.

Sphinx's ``linkcheck`` builder checks external links (over the network); ``-n`` catches broken
cross-references while building.  This checks what ends up in the HTML: relative links between
pages, images, stylesheets and scripts, and the fragment of every link into the site.

Usage: ``python docs/check_links.py docs/_build/html``; exits 1 and lists what is broken.
"""

from __future__ import annotations

import pathlib
import sys
from html.parser import HTMLParser
from urllib.parse import unquote, urlsplit

EXTERNAL = ("http", "https", "mailto", "javascript", "data", "ftp", "tel")


class _Page(HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.ids, self.links = set(), []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        for key in ("id", "name") if tag == "a" else ("id",):
            if attrs.get(key):
                self.ids.add(attrs[key])
        for key in ("href", "src"):
            value = attrs.get(key)
            if value is not None and not (tag == "link" and attrs.get("rel") in ("preconnect", "dns-prefetch")):
                self.links.append((tag, key, value, self.getpos()[0]))


def _parse(path, cache):
    if path not in cache:
        page = _Page()
        page.feed(path.read_text(encoding="utf-8", errors="replace"))
        cache[path] = page
    return cache[path]


def check(root):
    """List of ``"page:line: problem"`` strings for every broken internal link under ``root``."""
    root = pathlib.Path(root).resolve()
    cache, problems = {}, []
    # _static/ holds the theme's assets (some are Jinja templates named .html), not pages
    pages = sorted(p for p in root.rglob("*.html") if "_static" not in p.relative_to(root).parts)
    if not pages:
        return [f"{root}: no HTML pages (build the site first)"]
    for page in pages:
        for tag, key, link, line in _parse(page, cache).links:
            parts = urlsplit(link)
            if parts.scheme in EXTERNAL or parts.netloc or link.startswith("//"):
                continue
            if parts.scheme == "file":
                problems.append(f"{page.relative_to(root)}:{line}: absolute file link {link!r}")
                continue
            target = page if not parts.path else (page.parent / unquote(parts.path)).resolve()
            if target.is_dir():
                target = target / "index.html"
            try:
                target.relative_to(root)
            except ValueError:
                problems.append(f"{page.relative_to(root)}:{line}: {key}={link!r} leaves the site")
                continue
            if not target.exists():
                problems.append(f"{page.relative_to(root)}:{line}: {key}={link!r} -> missing {target.relative_to(root)}")
                continue
            frag = unquote(parts.fragment)
            if frag and target.suffix == ".html" and frag not in _parse(target, cache).ids:
                problems.append(f"{page.relative_to(root)}:{line}: {key}={link!r} -> no id {frag!r} in "
                                f"{target.relative_to(root)}")
    return problems


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    root = argv[0] if argv else "docs/_build/html"
    problems = check(root)
    for p in problems:
        print(p)
    n = len([p for p in pathlib.Path(root).rglob("*.html") if "_static" not in p.parts])
    print(f"check_links: {n} pages, {len(problems)} broken internal link(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
