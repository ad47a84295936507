"""The documentation site's own machinery, on tiny synthetic inputs (the real build runs in CI).

* ``scripts/check_site.py``: a page passes only when it rendered, its images are non-empty
  files, a notebook page has figures, every internal link (and ``#anchor``) resolves, and its
  formulas were typeset by MathJax, and its prose holds no markup left unparsed (a stray
  ``$``, a backtick or a role shown as text, a one-name tuple such as "errors (fractions,)");
  each kind of defect is planted in a small site (or a synthetic DOM) and must be reported.
* ``docs/conf.py``: the docstring work-arounds (malformed simple tables shown verbatim,
  footnotes as plain text, one field per name of an "a, b" attribute entry, checked on a
  real Sphinx build of a tiny module), the toctree globs dropped while a page does not exist
  yet, and the site without the repository's design records (``notes/``).
* The API reference lists every public name of ``dynsys``; display math in the sources stands
  in blocks of its own.
"""

from __future__ import annotations

import importlib.util
import re
import shutil
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PNG = bytes.fromhex("89504e470d0a1a0a0000000d4948445200000001000000010806000000"
                    "1f15c4890000000d4944415478da63f8cfc0f01f0005000201e2d6d7ab00"
                    "00000049454e44ae426082")  # a valid 1x1 PNG


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


check_site = _load("check_site", ROOT / "scripts" / "check_site.py")
conf = _load("docs_conf", ROOT / "docs" / "conf.py")


def _page(body: str, title: str = "t") -> str:
    return (f"<!doctype html><html><head><title>{title}</title></head><body>"
            f"<main><article>{body}</article></main></body></html>")


@pytest.fixture
def site(tmp_path: Path) -> Path:
    """A correct three-page site: an index, a guide with an anchor, a notebook with a figure."""
    (tmp_path / "notebooks").mkdir()
    (tmp_path / "_images").mkdir()
    (tmp_path / "_images" / "fig.png").write_bytes(PNG)
    (tmp_path / "index.html").write_text(_page(
        '<p>Home</p><a href="guide.html#usage">guide</a> <a href="notebooks/nb.html">nb</a> '
        '<a href="https://example.org/">external</a> <a href="#top">top</a><span id="top"></span>'))
    (tmp_path / "guide.html").write_text(_page(
        '<h2 id="usage">Usage</h2><p>text</p><a href="index.html">home</a>'))
    (tmp_path / "notebooks" / "nb.html").write_text(_page(
        '<p>A notebook</p><img src="../_images/fig.png"><a href="../index.html">up</a>'))
    return tmp_path


def _problems(site: Path) -> list[str]:
    n, problems = check_site.check_site(site, chromium=None)
    assert n == len(check_site.pages_of(site))
    return problems


def test_a_correct_site_passes(site):
    assert check_site.pages_of(site) == [site / "guide.html", site / "index.html",
                                         site / "notebooks" / "nb.html"]
    assert _problems(site) == []


def test_broken_link_and_missing_anchor_are_reported(site):
    (site / "guide.html").write_text(_page(
        '<p id="usage">x</p><a href="missing.html">a</a> <a href="index.html#nowhere">b</a>'))
    problems = _problems(site)
    assert problems == ["guide.html: broken link 'missing.html'",
                        "guide.html: link 'index.html#nowhere': no element with id 'nowhere'"]


def test_missing_or_empty_image_and_a_notebook_without_figures_are_reported(site):
    (site / "_images" / "fig.png").write_bytes(b"")
    problems = _problems(site)
    assert problems == ["notebooks/nb.html: image '../_images/fig.png' is missing or empty",
                        "notebooks/nb.html: a notebook page without figures"]


def test_unrendered_page_and_cell_errors_are_reported(site):
    (site / "guide.html").write_text("<html><body><div>no main</div></body></html>")
    (site / "notebooks" / "nb.html").write_text(_page(
        '<img src="../_images/fig.png"><pre>Traceback (most recent call last):</pre>'))
    problems = _problems(site)
    assert "guide.html: no rendered main content" in problems
    assert any(p.startswith("notebooks/nb.html: shows an error") for p in problems)


def test_links_out_of_the_site_and_asset_folders(site):
    (site / "_static").mkdir()
    (site / "_static" / "x.html").write_text("<html></html>")  # an asset, not a page
    (site / "guide.html").write_text(_page(
        '<p id="usage">x</p><a href="../../etc/passwd">out</a>'))
    assert _problems(site) == ["guide.html: link '../../etc/passwd' leaves the site"]


def test_inline_images_count_when_non_empty(site):
    (site / "notebooks" / "nb.html").write_text(_page(
        '<p>x</p><img src="data:image/png;base64,iVBORw0KGgo=">'))
    assert _problems(site) == []
    (site / "notebooks" / "nb.html").write_text(_page('<p>x</p><img src="data:image/png;base64,">'))
    assert _problems(site) == ["notebooks/nb.html: empty inline image",
                               "notebooks/nb.html: a notebook page without figures"]


@pytest.mark.skipif(shutil.which("chromium") is None, reason="chromium not installed")
def test_chromium_renders_the_tiny_site(site):
    """The real browser path: the DOM Chromium dumps passes the same checks."""
    n, problems = check_site.check_site(site, shutil.which("chromium"), jobs=2)
    assert (n, problems) == (3, [])
    dom = check_site.render(shutil.which("chromium"), site / "guide.html")
    assert 'id="usage"' in dom


#: a formula as MathJax 3 (CHTML) leaves it in the DOM: the TeX source replaced by its output
MJX = ('<mjx-container class="MathJax CtxtMenu_Attached_0" jax="CHTML" tabindex="0">'
       '<mjx-math class="MJX-TEX"><mjx-mi class="mjx-i"><mjx-c class="mjx-c1D465"></mjx-c>'
       '</mjx-mi></mjx-math><mjx-assistive-mml display="inline"><math><mi>x</mi></math>'
       '</mjx-assistive-mml></mjx-container>')
INLINE = '<span class="math notranslate nohighlight">{}</span>'
DISPLAY = '<div class="math notranslate nohighlight" id="equation-1">{}</div>'


def _math(body: str) -> list[str]:
    return check_site.math_problems("theory.html", check_site.parse(_page(body)))


def test_typeset_formulas_pass_and_tex_in_code_is_not_math():
    page = check_site.parse(_page(f"<p>Let {INLINE.format(MJX)} and</p>{DISPLAY.format(MJX)}"
                                  "<pre>print(r'\\(x\\)', '$$')</pre><code>\\begin{align}</code>"))
    assert (page.math_elements, page.math_rendered, page.mjx_containers) == (2, 2, 2)
    assert page.tex_source == [] and page.math_errors == []
    assert _math("<p>no formulas here, $5 and $6</p>") == []  # single dollars are prose


def test_formulas_left_as_tex_source_are_reported():
    """What an offline browser shows when MathJax is not served by the site (a CDN)."""
    body = ("<p>Let " + INLINE.format(r"\(x^2\)") + " be</p>" + DISPLAY.format(r"\[y = 1\]")
            + f"<p>{INLINE.format(MJX)}</p>")
    assert _math(body) == [
        "theory.html: 2 of 3 formula(s) not rendered (no MathJax output, "
        "1 <mjx-container> in the page)",
        "theory.html: TeX source shown as text (2 place(s)), first: \\(x^2\\)"]
    # TeX outside Sphinx's math elements (a $$ block MyST did not parse, an amsmath
    # environment): reported as source even when every math element rendered
    assert _math(f"<p>{INLINE.format(MJX)}</p><p>$$a$$</p><div>\\begin{{align}}b</div>") == [
        "theory.html: TeX source shown as text (2 place(s)), first: $$a$$"]


def test_mathjax_errors_are_reported():
    err = ('<mjx-container jax="CHTML"><mjx-math><mjx-merror data-mjx-error='
           '"Undefined control sequence \\foo"><mjx-mtext>\\foo</mjx-mtext></mjx-merror>'
           '</mjx-math></mjx-container>')
    assert _math(INLINE.format(err)) == [
        "theory.html: MathJax error: Undefined control sequence \\foo"]


def test_a_page_with_unrendered_math_fails_the_site_check(site):
    (site / "guide.html").write_text(_page(
        '<h2 id="usage">Usage</h2><p>' + INLINE.format(r"\(v = 0\)") + "</p>"))
    problems = _problems(site)
    assert problems[0] == ("guide.html: 1 of 1 formula(s) not rendered (no MathJax output, "
                           "0 <mjx-container> in the page)")
    assert len(problems) == 2 and problems[1].startswith("guide.html: TeX source shown")
    assert "--virtual-time-budget=5000" in check_site.CHROMIUM_FLAGS  # MathJax runs first


def _offline_mathjax() -> Path | None:
    """MathJax 3 as ``sphinx-mathjax-offline`` ships it (the docs extra), or None."""
    spec = importlib.util.find_spec("sphinx-mathjax-offline")
    if spec is None or spec.origin is None:
        return None
    path = Path(spec.origin).parent / "static" / "mathjax"
    return path if (path / "tex-chtml.js").is_file() else None


@pytest.mark.skipif(shutil.which("chromium") is None or _offline_mathjax() is None,
                    reason="chromium or sphinx-mathjax-offline not installed")
def test_chromium_typesets_formulas_with_the_sites_own_mathjax(site):
    """Offline: MathJax loaded from the site's _static typesets a formula before the dump."""
    shutil.copytree(_offline_mathjax(), site / "_static" / "mathjax")
    script = '<script defer src="_static/mathjax/tex-chtml.js"></script>'
    html = _page('<h2 id="usage">Usage</h2><p>' + INLINE.format(r"\(v = \sqrt{\mu}\)")
                 + "</p>" + DISPLAY.format(r"\[\dot x = f(x)\]"))
    (site / "guide.html").write_text(html.replace("</head>", script + "</head>"))
    dom = check_site.render(shutil.which("chromium"), site / "guide.html")
    page = check_site.parse(dom)
    assert (page.math_elements, page.math_rendered) == (2, 2) and page.mjx_containers >= 2
    assert check_site.math_problems("guide.html", page) == []
    (site / "_static" / "mathjax" / "tex-chtml.js").unlink()  # as if served from nowhere
    dom = check_site.render(shutil.which("chromium"), site / "guide.html")
    assert check_site.math_problems("guide.html", check_site.parse(dom))[0].startswith(
        "guide.html: 2 of 2 formula(s) not rendered")


def test_the_docs_serve_mathjax_themselves():
    assert "sphinx-mathjax-offline" in conf.extensions


def test_malformed_table_is_shown_verbatim_and_good_tables_are_kept():
    bad = ["Intro.", "", "=====  ===", "a      b", "=====  ===", "long_name_x  c",
           "=====  ===", "", "After."]
    good = ["=====  ===", "a      b", "=====  ===", "x      y", "=====  ===", ""]
    lines = list(bad)
    conf.fix_docstring(None, "module", "m.bad", None, {}, lines)
    k = lines.index("::")
    assert lines[:2] == ["Intro.", ""] and lines[k + 2:k + 7] == ["    " + ln for ln in bad[2:7]]
    assert lines[-1] == "After." and "m.bad" in conf.DOCSTRING_FIXES
    kept = list(good)
    conf.fix_docstring(None, "module", "m.good", None, {}, kept)
    assert kept == good and "m.good" not in conf.DOCSTRING_FIXES


def test_footnotes_become_plain_text():
    lines = ["Shooting [1]_ and [HNW]_.", "", ".. [1] R. Seydel, *Practical*", "   ch. 7.",
             ".. [HNW] E. Hairer"]
    conf.fix_docstring(None, "function", "m.f", None, {}, lines)
    assert lines == ["Shooting [1] and [HNW].", "", "", "[1] R. Seydel, *Practical*", "ch. 7.",
                     "", "[HNW] E. Hairer"]


def test_toctree_globs_without_pages_are_dropped(monkeypatch, tmp_path):
    (tmp_path / "models.md").write_text("# m")
    (tmp_path / "cycles.md").write_text("# c")
    monkeypatch.setattr(conf, "DOCS", tmp_path)
    source = ["```{toctree}\n:glob:\n\nmodels\ncycles*\ncontinuation*\n```\n"]
    conf.drop_empty_globs(None, "index", source)
    assert source == ["```{toctree}\n:glob:\n\nmodels\ncycles*\n```\n"]
    other = ["continuation*\n"]
    conf.drop_empty_globs(None, "models", other)  # only the index is edited
    assert other == ["continuation*\n"]


def test_api_reference_lists_every_public_name():
    import dynsys

    text = conf.api_index_text()
    for name in dynsys.__all__:
        if name in ("collective", "models"):
            assert f"`dynsys.{name}`" in text
        else:
            assert f"   ~{dynsys._EXPORTS[name]}.{name}\n" in text, name
    assert text.count("   ~dynsys.") == len(dynsys.__all__) - 2


def test_api_pages_cover_every_public_module():
    modules = conf.public_modules("dynsys.analysis")
    assert modules[0] == "dynsys.analysis" and "dynsys.analysis.lyapunov.spectrum" in modules
    assert not any(part.startswith("_") for m in modules for part in m.split("."))
    assert set(conf.API_PAGES) == {f"dynsys.{p}" for p in
                                   ("core", "integration", "analysis", "sweeps", "models",
                                    "studies", "collective", "continuum", "cli")}


def test_loading_the_configuration_leaves_the_environment_alone():
    """conf.py sets the kernels' MPLBACKEND only when a build starts (not for the test run)."""
    import os

    before = dict(os.environ)
    _load("docs_conf_again", ROOT / "docs" / "conf.py")
    assert dict(os.environ) == before


def test_getting_started_gives_the_commands():
    text = (ROOT / "docs" / "getting-started.md").read_text()
    assert 'pip install -e ".[dev]" && dynsys classify --gamma 1 --b3 0.844\npytest\n' in text
    assert "python -m sphinx -W -b html docs docs/_build/html" in text


# ------------------------------------------------------------- markup left in the prose


def test_a_stray_dollar_fails_the_site_check(site):
    """What theory.md showed: ``$$...$$`` inside a list item's paragraph, which MyST parses as
    ``$`` + an inline formula + ``$`` (the formula renders; the dollars stay as text)."""
    (site / "guide.html").write_text(_page(
        '<h2 id="usage">Usage</h2><ul><li><p>The straight state loses stability at $'
        + INLINE.format(MJX) + "$ at the paper&#x27;s parameters.</p></li></ul>"))
    assert _problems(site) == [
        "guide.html: a stray '$' (unparsed math) in 1 place(s), first: "
        "\"ight state loses stability at $\u2026$ at the paper's parameters.\""]


def test_dollars_in_code_and_formulas_are_not_prose(site):
    """``$`` belongs to code blocks, inline code, formulas (typeset or not: an unrendered one
    is the math check's finding, reported once) and MathJax's own output."""
    mjx_dollar = MJX.replace("<mi>x</mi>", "<mi>$</mi>")
    (site / "guide.html").write_text(_page(
        '<h2 id="usage">Usage</h2><pre>$ dynsys classify --json</pre>'
        "<p>set <code>$DYNSYS_CACHE_DIR</code>, <kbd>$</kbd>, " + INLINE.format(mjx_dollar)
        + "</p><script>var a = '$';</script>"))
    assert _problems(site) == []
    # an object's signature is code: a module constant's value with matplotlib labels
    (site / "guide.html").write_text(_page(
        '<h2 id="usage">Usage</h2><dl class="py data"><dt class="sig sig-object py" id="S">'
        '<span class="sig-name descname">STYLE</span><em class="property"> = {&#x27;label&#x27;:'
        " &#x27;$b_3$&#x27;}</em></dt><dd><p>Line styles.</p></dd></dl>"))
    assert _problems(site) == []
    (site / "guide.html").write_text(_page(
        '<h2 id="usage">Usage</h2><p>' + INLINE.format(r"\(\$5\)") + "</p>"))
    problems = _problems(site)
    assert len(problems) == 2 and "formula(s) not rendered" in problems[0]
    assert problems[1].startswith("guide.html: TeX source shown as text")


def test_a_role_or_an_unbalanced_literal_shown_as_text_fails(site):
    """An unbalanced inline literal in a docstring (``:math:`u_c = ` bound``) leaves the role
    and its backticks in the page; a role MyST or docutils did not know, the same."""
    (site / "guide.html").write_text(_page(
        '<h2 id="usage">Usage</h2><dl class="field-list"><dd><p>Bounds: :math:`u_c = ` bound'
        "</p></dd></dl><p>see :py:func:`integrate`</p>"))
    assert _problems(site) == [
        "guide.html: a Sphinx role shown as text in 2 place(s), first: "
        "'Bounds: :math:`u_c = ` bound'",
        "guide.html: a stray backtick (unparsed literal or role) in 2 place(s), first: "
        "'Bounds: :math:`u_c = ` bound'"]


def test_a_one_name_tuple_fails_and_real_tuples_pass(site):
    """Sphinx's rendering of ``:ivar fractions, errors:`` (the attribute ``errors`` of type
    ``fractions,``), read across the elements it is made of; a tuple in code, a pair in
    parentheses and a parenthesis closed after inline code are not it."""
    glitch = ('<dl class="field-list simple"><dt class="field-odd">Variables<span '
              'class="colon">:</span></dt><dd class="field-odd"><ul class="simple"><li><p>'
              "<strong>labels</strong> – Label of each initial condition.</p></li><li><p>"
              "<strong>errors</strong> (<em>fractions,</em>) – Basin fraction of each "
              "attractor and its binomial standard error.</p></li></ul></dd></dl>")
    (site / "guide.html").write_text(_page('<h2 id="usage">Usage</h2>' + glitch))
    assert _problems(site) == [
        "guide.html: a one-name tuple (a field naming two names read as 'type name') in "
        "1 place(s), first: 'errors (fractions,) – Basin fraction of each attr'"]
    (site / "guide.html").write_text(_page(
        '<h2 id="usage">Usage</h2><p>shape <code>(n,)</code>, the pair (a, b), '
        "(measured, <code>benchmarks/bench_cycles.py</code>).</p><ul><li><p><strong>x, "
        "density</strong> (<em>ndarray, shape (bins,)</em>) – bin centres</p></li></ul>"
        "<dl><dd><p>(m,) int64, observable index or -1</p></dd></dl>"))
    assert _problems(site) == []


def _napoleon(doc: str) -> list[str]:
    from sphinx.ext.napoleon import Config
    from sphinx.ext.napoleon.docstring import NumpyDocstring

    config = Config(napoleon_use_ivar=conf.napoleon_use_ivar,
                    napoleon_use_rtype=conf.napoleon_use_rtype,
                    napoleon_preprocess_types=conf.napoleon_preprocess_types)
    return str(NumpyDocstring(doc, config, what="class")).splitlines()


PAIRED = """Result of a count.

Attributes
----------
labels
    Label of each initial condition.
fractions, errors : ndarray
    Basin fraction of each attractor and its binomial standard error;
    one per attractor.
status, message
    Those of the attractor reached.
"""


def test_attribute_entries_naming_two_names_get_one_field_each():
    lines = _napoleon(PAIRED)
    # what Sphinx reads as the attribute "errors" of type "fractions,"
    assert (":ivar fractions, errors: Basin fraction of each attractor and its binomial "
            "standard error;") in lines
    conf.split_paired_fields(None, "class", "m.C", None, {}, lines)
    fields = [ln for ln in lines if ln.startswith(":")]
    assert [f.split(":")[1] for f in fields] == ["ivar labels", "ivar fractions", "ivar errors",
                                                 "vartype fractions", "vartype errors",
                                                 "ivar status", "ivar message"]
    k = lines.index(":ivar errors: Basin fraction of each attractor and its binomial "
                    "standard error;")
    assert lines[k + 1].strip() == "one per attractor."  # the description, continued
    assert ":vartype errors: ndarray" in lines
    kept = _napoleon(PAIRED.replace("fractions, errors", "fractions").replace(
        "status, message", "status"))
    before = list(kept)
    conf.split_paired_fields(None, "class", "m.C", None, {}, kept)
    assert kept == before


def test_the_paired_field_hook_runs_after_napoleon():
    calls = []

    class App:
        def connect(self, event, handler, priority=500):
            calls.append((event, handler, priority))

    conf.setup(App())
    (priority,) = [p for e, h, p in calls if h is conf.split_paired_fields]
    assert priority > 500  # napoleon's autodoc-process-docstring handler has the default 500


MODULE = '''"""A tiny module."""


class BasinCount:
    """{doc}"""
'''


# Sphinx 9's napoleon reads autodoc's options through a deprecated mapping interface
@pytest.mark.filterwarnings("ignore:The mapping interface for autodoc options")
def test_a_sphinx_build_of_a_paired_attribute_renders_both_names(tmp_path):
    """The real path: autodoc + napoleon + Sphinx's field lists, then the site check's
    reading of the prose; without the hook the page shows "errors (fractions,)"."""
    from sphinx.application import Sphinx

    (tmp_path / "paired_mod.py").write_text(MODULE.format(doc=PAIRED.replace("\n", "\n    ")))
    src = tmp_path / "src"
    src.mkdir()
    (src / "index.rst").write_text("Title\n=====\n\n.. autoclass:: paired_mod.BasinCount\n")
    (src / "conf.py").write_text("extensions = ['sphinx.ext.autodoc', 'sphinx.ext.napoleon']\n"
                                 "napoleon_use_ivar = True\nnapoleon_use_rtype = False\n")

    def build(hook: bool) -> list[str]:
        out = tmp_path / f"html-{hook}"
        app = Sphinx(str(src), str(src), str(out), str(out / ".doctrees"), "html",
                     status=None, warning=None, freshenv=True)
        if hook:
            app.connect("autodoc-process-docstring", conf.split_paired_fields, priority=600)
        app.build()
        return check_site.parse((out / "index.html").read_text()).prose

    sys.path.insert(0, str(tmp_path))
    try:
        without, with_hook = build(False), build(True)
    finally:
        sys.path.remove(str(tmp_path))
        sys.modules.pop("paired_mod", None)
    assert any("errors (fractions,)" in run for run in without)
    assert check_site.prose_problems("index.html", check_site.parse(
        (tmp_path / "html-False" / "index.html").read_text()))
    assert not any("(fractions,)" in run for run in with_hook)
    assert any(run.startswith("fractions (ndarray)") for run in with_hook), with_hook
    assert any(run.startswith("errors (ndarray)") for run in with_hook)
    assert check_site.prose_problems("index.html", check_site.parse(
        (tmp_path / "html-True" / "index.html").read_text())) == []


# ------------------------------------------------------------------- sources of the site


def test_display_math_stands_in_blocks_of_its_own():
    """``$$`` inside a paragraph (after text on the line before, no blank line) is shown by
    MyST as ``$`` + formula + ``$``; a block must open after a blank line."""
    bad = []
    sources = [*sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "docs").glob("*/*.md")),
               *sorted((ROOT / "notebooks").glob("*.md"))]
    for path in sources:
        if path.parent.name in ("notebooks", "api", "notes") and path.parent.parent.name == "docs":
            continue  # generated copies
        lines = path.read_text().splitlines()
        in_block = False
        for k, line in enumerate(lines):
            text = line.strip()
            if in_block:
                in_block = not text.endswith("$$")
                continue
            if not text.startswith("$$"):
                if "$$" in text:
                    bad.append(f"{path.relative_to(ROOT)}:{k + 1}: $$ inside a line")
                continue
            if k and lines[k - 1].strip():
                bad.append(f"{path.relative_to(ROOT)}:{k + 1}: $$ after text, no blank line")
            in_block = not (len(text) > 2 and text.endswith("$$"))
    assert bad == []


def test_the_site_is_about_dynsys_not_about_how_it_was_made():
    """The repository's design records (``notes/``) are not copied into the site; the pages
    link the validation pages instead, and no page speaks of sessions or helpers."""
    assert "notes" in conf.exclude_patterns
    index = (ROOT / "docs" / "index.md").read_text()
    assert "notes/*" not in index and "validation/index" in index
    pages = [*sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "docs" / "validation").glob(
        "*.md")), *sorted((ROOT / "notebooks").glob("*.md"))]
    for path in pages:
        text = path.read_text()
        assert "notes/" not in text, path
        assert not re.search(r"\bsessions?\b|\bhelpers?\b", text, re.I), path
