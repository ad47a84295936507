"""Look at the built documentation site as a reader would, in headless Chromium.

Every HTML page of the site is opened with ``chromium --headless --dump-dom`` (the DOM after
the page's scripts ran) and checked:

* the page rendered: Chromium exited cleanly and the DOM has a ``<main>``/``<article>`` with
  text, and no error output of a notebook cell (a traceback in the page);
* every image resolves to a non-empty file of the site (or a non-empty ``data:`` URI), and
  every notebook page (``notebooks/...``) shows at least one image (its figures);
* every link inside the site resolves: the target file exists and, for ``page.html#anchor``,
  the target page has an element with that ``id``;
* the formulas render: on a page with math (Sphinx's ``class="math"`` elements), each of them
  holds MathJax's output (``<mjx-container>``) once the page's scripts ran
  (``--virtual-time-budget``, so MathJax finishes before the DOM is dumped), no TeX source
  (``\\(``, ``\\[``, ``$$``, ``\\begin{``) is left in the page's text outside code, and MathJax
  reported no error (``<mjx-merror>``). MathJax is served by the site itself
  (``sphinx-mathjax-offline``), so this holds without network;
* no markup is left in the prose (the page's text outside code, object signatures, MathJax's
  output and math elements, read across inline elements): no ``$`` (a formula MyST did not
  parse, e.g. ``$$`` inside a paragraph, shows as ``$`` + formula + ``$``), no backtick and no
  role (``:func:`name```, an unbalanced inline literal), and no one-name tuple such as
  ``errors (fractions,)`` (Sphinx's reading of an entry documenting two names at once).

Usage::

    python scripts/check_site.py [docs/_build/html] [--chromium PATH] [--jobs 2]

Exit status 0 when every page passes, 1 otherwise (one line per problem on stderr), 2 when
the site or Chromium is missing.
"""

from __future__ import annotations

import argparse
import base64
import os
import re
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

#: Chromium's flags: no sandbox (CI runs as root), no network services, a throw-away profile
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync",
                  # virtual time: the dump waits until the page's scripts (MathJax's typesetting,
                  # its fonts and components loaded from _static) are idle, at most 5 s of
                  # page time; loads pause virtual time, so a slow machine does not cut it short
                  "--virtual-time-budget=5000")
#: folders of a Sphinx build that hold assets, not pages
ASSET_DIRS = {"_static", "_sources", "_images", "_modules", ".doctrees", "_downloads"}
#: text that only appears in a page when a notebook cell failed
ERROR_MARKERS = ("Traceback (most recent call last)",)
#: TeX delimiters that MathJax replaces; in a page's text (outside code) they mean a formula
#: shown as source
TEX_SOURCE = re.compile(r"\\\(|\\\[|\$\$|\\begin\{")
#: markup left in a page's prose (outside code, MathJax output and math elements): name and
#: pattern; each is a source construct Sphinx or MyST did not turn into what it means
PROSE_MARKUP = (
    ("a stray '$' (unparsed math)", re.compile(r"\$")),
    ("a Sphinx role shown as text", re.compile(r":(?:[a-z]+:)?[a-z]+:`")),
    ("a stray backtick (unparsed literal or role)", re.compile(r"`")),
    # a field list's entry starts a run: "name (type) – description"; a type ending in a
    # comma is Sphinx's reading of ":ivar a, b:" as ":ivar type name:" ("b (a,)"); tuples
    # elsewhere ("shape (n,)") are not at that place
    ("a one-name tuple (a field naming two names read as 'type name')",
     re.compile(r"^\S+ \([^()]*,\s*\)")),
)
#: elements whose text is not prose: code, scripts, the window title
RAW_TAGS = {"script", "style", "pre", "code", "textarea", "noscript", "title", "kbd", "samp"}
#: classes of elements that hold code, not prose: Sphinx's object signatures (an attribute's
#: value, e.g. a dict of matplotlib labels with ``$...$``, is shown there as text)
RAW_CLASSES = {"sig"}
#: elements whose text is not shown in the page
HIDDEN_TAGS = {"script", "style", "textarea", "noscript", "title"}
#: what stands for inline code and formulas in the prose (matched by no PROSE_MARKUP pattern)
PLACEHOLDER = "\u2026"
#: elements that end a run of prose (their text is not read on with the next element's)
BLOCK_TAGS = {"p", "div", "li", "dt", "dd", "td", "th", "tr", "table", "ul", "ol", "dl", "h1",
              "h2", "h3", "h4", "h5", "h6", "pre", "blockquote", "section", "article", "main",
              "nav", "header", "footer", "aside", "figure", "figcaption", "caption", "br", "hr",
              "body", "details", "summary", "form", "label", "button", "option", "select"}
#: elements without an end tag (not pushed on the parser's stack)
VOID_TAGS = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta",
             "param", "source", "track", "wbr"}


@dataclass
class Page:
    """What a page holds: link targets, image sources, element ids, visible text."""

    links: list[str] = field(default_factory=list)
    images: list[str] = field(default_factory=list)
    ids: set[str] = field(default_factory=set)
    has_main: bool = False
    text_chars: int = 0
    #: Sphinx's math elements (``class="math"``), and how many of them hold MathJax output
    math_elements: int = 0
    math_rendered: int = 0
    #: MathJax output elements (``<mjx-container>``)
    mjx_containers: int = 0
    #: MathJax's error messages (``<mjx-merror data-mjx-error=...>``)
    math_errors: list[str] = field(default_factory=list)
    #: text snippets with TeX delimiters outside code and outside MathJax output
    tex_source: list[str] = field(default_factory=list)
    #: the page's prose: text outside code, MathJax output and math elements, one string per
    #: run of inline text (block elements end a run)
    prose: list[str] = field(default_factory=list)


class _Collector(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.page = Page()
        self._main_depth = 0
        self._skip = 0
        # open elements: (tag, index of the math element it opens or -1, whether it holds
        # code); an end tag closes up to its nearest open match (tolerates unclosed <p>/<li>
        # of raw HTML)
        self._open: list[tuple[str, int, bool]] = []
        self._rendered: list[bool] = []  # per math element: holds an <mjx-container>
        self._run: list[str] = []  # the current run of prose

    def _end_run(self) -> None:
        text = "".join(self._run).strip()
        if text:
            self.page.prose.append(" ".join(text.split()))
        self._run = []

    def _inside(self, tags: set[str]) -> bool:
        return any(t in tags for t, _, _ in self._open)

    def _in_code(self) -> bool:
        """Inside code: a RAW_TAGS element, MathJax's output or an element of RAW_CLASSES."""
        return any(t in RAW_TAGS or t == "mjx-container" or raw for t, _, raw in self._open)

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = {k: v or "" for k, v in attrs}
        if tag in BLOCK_TAGS:
            self._end_run()
        math = -1
        if "math" in a.get("class", "").split():
            math = len(self._rendered)
            self._rendered.append(False)
        if tag == "mjx-container":
            self.page.mjx_containers += 1
            inner = next((m for _, m, _ in reversed(self._open) if m >= 0), -1)
            if inner >= 0:
                self._rendered[inner] = True
        if tag == "mjx-merror":
            self.page.math_errors.append(a.get("data-mjx-error", "") or "(no message)")
        if tag not in VOID_TAGS:
            self._open.append((tag, math, bool(RAW_CLASSES.intersection(
                a.get("class", "").split()))))
        if "id" in a:
            self.page.ids.add(a["id"])
        if "name" in a and tag == "a":
            self.page.ids.add(a["name"])
        if tag == "a" and "href" in a:
            self.page.links.append(a["href"])
        if tag == "img":
            self.page.images.append(a.get("src", ""))
        if tag in ("main", "article"):
            self.page.has_main = True
            self._main_depth += 1
        if tag in ("script", "style"):
            self._skip += 1

    def handle_startendtag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.handle_starttag(tag, attrs)
        if tag not in VOID_TAGS and self._open and self._open[-1][0] == tag:
            self._open.pop()  # <x/>: opened and closed at once

    def handle_endtag(self, tag: str) -> None:
        if tag in BLOCK_TAGS:
            self._end_run()
        for k in range(len(self._open) - 1, -1, -1):
            if self._open[k][0] == tag:
                del self._open[k:]
                break
        if tag in ("main", "article") and self._main_depth:
            self._main_depth -= 1
        if tag in ("script", "style") and self._skip:
            self._skip -= 1

    def handle_data(self, data: str) -> None:
        if self._main_depth and not self._skip:
            self.page.text_chars += len(data.strip())
        if not self._in_code():
            m = TEX_SOURCE.search(data)
            if m:
                self.page.tex_source.append(data[max(0, m.start() - 20):m.start() + 40].strip())
            if not any(k >= 0 for _, k, _ in self._open):  # outside Sphinx's math elements
                self._run.append(data)
                return
        if not self._inside(HIDDEN_TAGS):
            # inline code or a formula: not read, but it holds the place of its text, so
            # "(measured, <code>x</code>)" is not the one-name tuple "(measured, )"
            self._run.append(PLACEHOLDER)

    def close(self) -> None:
        super().close()
        self._end_run()
        self.page.math_elements = len(self._rendered)
        self.page.math_rendered = sum(self._rendered)


def parse(html: str) -> Page:
    """Links, images, ids and the amount of main text of an HTML document.

    Parameters
    ----------
    html : str
        The document.

    Returns
    -------
    Page
    """
    collector = _Collector()
    collector.feed(html)
    collector.close()
    return collector.page


def pages_of(site: Path) -> list[Path]:
    """Every HTML page of a built site, outside the asset folders, sorted."""
    return sorted(p for p in site.rglob("*.html")
                  if not ASSET_DIRS.intersection(p.relative_to(site).parts))


def _internal_target(href: str) -> tuple[str, str] | None:
    """(path, fragment) of a link inside the site, or None for external/special links."""
    parts = urlsplit(href)
    if parts.scheme or parts.netloc or href.startswith(("mailto:", "javascript:", "data:")):
        return None
    return unquote(parts.path), unquote(parts.fragment)


def math_problems(name: str, page: Page) -> list[str]:
    """Problems of a page's formulas: not typeset by MathJax, TeX source shown, MathJax errors.

    Parameters
    ----------
    name : str
        The page's path in the site (the messages' prefix).
    page : Page
        The parsed DOM (after Chromium ran the page's scripts).

    Returns
    -------
    list of str
        Empty when the page has no math, or when every math element holds MathJax output,
        no TeX delimiter is left in its text outside code and MathJax reported no error.
    """
    problems = []
    missing = page.math_elements - page.math_rendered
    if missing:
        problems.append(f"{name}: {missing} of {page.math_elements} formula(s) not rendered "
                        f"(no MathJax output, {page.mjx_containers} <mjx-container> in the page)")
    if page.tex_source:
        problems.append(f"{name}: TeX source shown as text ({len(page.tex_source)} place(s)), "
                        f"first: {page.tex_source[0]}")
    for message in page.math_errors[:3]:
        problems.append(f"{name}: MathJax error: {message}")
    return problems


def prose_problems(name: str, page: Page) -> list[str]:
    """Markup left in a page's prose (:data:`PROSE_MARKUP`): one message per kind.

    Parameters
    ----------
    name : str
        The page's path in the site (the messages' prefix).
    page : Page
        The parsed DOM.

    Returns
    -------
    list of str
        Empty when no run of prose holds a stray ``$``, a backtick, a role or a one-name
        tuple; else, per kind, how many runs hold it and the first, in context.
    """
    problems = []
    for what, pattern in PROSE_MARKUP:
        hits = [(run, m) for run in page.prose if (m := pattern.search(run))]
        if hits:
            run, m = hits[0]
            context = run[max(0, m.start() - 30):m.end() + 30]
            problems.append(f"{name}: {what} in {len(hits)} place(s), first: {context!r}")
    return problems


def check_page(page_path: Path, dom: str, site: Path,
               ids_of: dict[Path, set[str]]) -> list[str]:
    """Problems of one rendered page (empty list: the page passes).

    Parameters
    ----------
    page_path : Path
        The page's file in the site.
    dom : str
        Its DOM as Chromium rendered it (or its HTML, for a check without a browser).
    site : Path
        The site's root folder.
    ids_of : dict
        Page file -> element ids, filled on demand from the files (for ``#anchor`` links).

    Returns
    -------
    list of str
        One message per problem, each starting with the page's path in the site.
    """
    name = page_path.relative_to(site).as_posix()
    page = parse(dom)
    problems = []
    if not page.has_main or page.text_chars == 0:
        problems.append(f"{name}: no rendered main content")
    for marker in ERROR_MARKERS:
        if marker in dom:
            problems.append(f"{name}: shows an error ({marker!r})")
    good_images = 0
    for src in page.images:
        if src.startswith("data:"):
            payload = src.split(",", 1)[1] if "," in src else ""
            ok = len(base64.b64decode(payload + "===", validate=False) if ";base64" in src
                     else payload) > 0
            if not ok:
                problems.append(f"{name}: empty inline image")
            good_images += ok
            continue
        target = _internal_target(src)
        if target is None:
            problems.append(f"{name}: external image {src!r} (the site must be self-contained)")
            continue
        file = (page_path.parent / target[0]).resolve()
        if not file.is_file() or file.stat().st_size == 0:
            problems.append(f"{name}: image {src!r} is missing or empty")
        else:
            good_images += 1
    if name.startswith("notebooks/") and good_images == 0:
        problems.append(f"{name}: a notebook page without figures")
    problems += math_problems(name, page)
    problems += prose_problems(name, page)
    for href in page.links:
        target = _internal_target(href)
        if target is None:
            continue
        path, fragment = target
        file = (page_path.parent / path).resolve() if path else page_path.resolve()
        if file.is_dir():
            file = file / "index.html"
        try:
            file.relative_to(site.resolve())
        except ValueError:
            problems.append(f"{name}: link {href!r} leaves the site")
            continue
        if not file.is_file():
            problems.append(f"{name}: broken link {href!r}")
            continue
        if fragment and file.suffix == ".html":
            if file == page_path.resolve():
                ids = page.ids
            else:
                if file not in ids_of:
                    ids_of[file] = parse(file.read_text(errors="replace")).ids
                ids = ids_of[file]
            if fragment not in ids:
                problems.append(f"{name}: link {href!r}: no element with id {fragment!r}")
    return problems


def render(chromium: str, page: Path, timeout: float = 120.0) -> str:
    """The DOM of ``page`` after Chromium loaded it (``--dump-dom``).

    Raises
    ------
    RuntimeError
        If Chromium failed or printed nothing.
    """
    with tempfile.TemporaryDirectory(prefix="check-site-") as profile:
        res = subprocess.run([chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}",
                              "--dump-dom", page.resolve().as_uri()],
                             capture_output=True, text=True, timeout=timeout)
    if res.returncode != 0 or not res.stdout.strip():
        raise RuntimeError(f"chromium exited {res.returncode}: {res.stderr.strip()[-300:]}")
    return res.stdout


def check_site(site: Path, chromium: str | None, jobs: int = 2) -> tuple[int, list[str]]:
    """Render and check every page; return (number of pages, problems).

    With ``chromium=None`` the files are parsed as they are (no browser; for tests).
    """
    pages = pages_of(site)
    ids_of: dict[Path, set[str]] = {}

    def one(page: Path) -> list[str]:
        try:
            dom = render(chromium, page) if chromium else page.read_text(errors="replace")
        except (RuntimeError, subprocess.TimeoutExpired) as exc:
            return [f"{page.relative_to(site).as_posix()}: did not render ({exc})"]
        return check_page(page, dom, site, ids_of)

    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        problems = [p for result in pool.map(one, pages) for p in result]
    return len(pages), problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("site", nargs="?", default="docs/_build/html", type=Path)
    parser.add_argument("--chromium", default=os.environ.get("CHROMIUM", "chromium"))
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args(argv)
    if not (args.site / "index.html").is_file():
        print(f"Error: no built site at {args.site} (build it first)", file=sys.stderr)
        return 2
    chromium = shutil.which(args.chromium)
    if chromium is None:
        print(f"Error: {args.chromium!r} not found (apt-get install -y chromium)", file=sys.stderr)
        return 2
    n, problems = check_site(args.site, chromium, args.jobs)
    for p in problems:
        print(p, file=sys.stderr)
    notebooks = sum(1 for p in pages_of(args.site)
                    if p.relative_to(args.site).parts[0] == "notebooks")
    print(f"{n} pages ({notebooks} notebook pages) rendered in Chromium; "
          f"{len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
