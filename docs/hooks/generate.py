"""mkdocs hook: pages that are generated from the code rather than written twice.

Markers replaced in a page's markdown:

``<!-- params: NAME -->`` (alone on its line)
    the parameter table of experiment NAME (name, unit, default, allowed range, meaning);
``<!-- experiments -->``
    every registered experiment with its title and reference page;
``<!-- cli -->``
    ``demwf --help`` and every sub-command's help, from the argparse parser;
``<!-- schema -->``
    the result file's schema, from :mod:`demwf.results.result`'s docstring.
"""

from __future__ import annotations

import re

_PARAMS = re.compile(r"^<!-- params: ([a-z0-9-]+) -->$", re.M)


def _params(name: str) -> str:
    from demwf import experiments

    exp = experiments.get(name)
    rows = ["| name | unit | default | allowed | meaning |", "|---|---|---|---|---|"]
    for p in exp.params:
        default = "derived" if p.default is None else (f"{p.default:g}" if isinstance(p.default, float)
                                                       else str(p.default))
        doc, allowed = (t.replace("|", "\\|") for t in (p.doc, p.range_text()))
        rows.append(f"| `{p.name}` | {p.unit} | {default} | {allowed} | {doc} |")
    return "\n".join(rows)


def _experiments() -> str:
    from demwf import experiments

    rows = ["| experiment | what it is |", "|---|---|"]
    for e in experiments.all_experiments():
        rows.append(f"| [`{e.name}`]({e.name}.md) | {e.title} |")
    return "\n".join(rows)


def _cli() -> str:
    from demwf.cli import build_parser

    ap = build_parser()
    out = ["```text", ap.format_help().rstrip(), "```"]
    sub = next(a for a in ap._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, parser in sub.choices.items():
        out += [f"\n## demwf {name}\n", "```text", parser.format_help().rstrip(), "```"]
    return "\n".join(out)


def _schema() -> str:
    import demwf.results.result as r

    doc = r.__doc__
    return "```text\n" + doc.split("\n\n", 1)[1].rstrip() + "\n```"


def on_page_markdown(markdown, page, config, files):
    markdown = _PARAMS.sub(lambda m: _params(m.group(1)), markdown)
    if "<!-- experiments -->" in markdown:
        markdown = markdown.replace("<!-- experiments -->", _experiments())
    if "<!-- cli -->" in markdown:
        markdown = markdown.replace("<!-- cli -->", _cli())
    if "<!-- schema -->" in markdown:
        markdown = markdown.replace("<!-- schema -->", _schema())
    return markdown
