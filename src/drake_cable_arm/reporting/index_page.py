"""A study folder's ``index.html`` (``write_index_page``): its tables (Markdown: headings,
paragraphs, lists and pipe tables are rendered), its figures with their captions, and links
to its files, in one page that opens from the folder (relative links, no network).
"""

import html
import json
import os
import re

from ..files import atomic_write, read_regular

MAX_PART = 50_000_000  # a table or captions file of a study page

STYLE = """
body { font-family: Georgia, 'DejaVu Serif', serif; max-width: 1100px; margin: 1.5em auto;
       padding: 0 1em; color: #222; line-height: 1.4; overflow-wrap: anywhere; }
h1 { font-size: 1.6em; border-bottom: 2px solid #444; padding-bottom: 0.2em; }
h2 { font-size: 1.25em; margin-top: 1.6em; border-bottom: 1px solid #bbb; }
h3 { font-size: 1.05em; }
.table-box { max-width: 100%; overflow-x: auto; margin: 0.6em 0 1em; }
table { border-collapse: collapse; font-size: 0.85em; overflow-wrap: normal; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.5em; text-align: right; }
td:first-child { white-space: nowrap; } /* a row's name on one line */
th { background: #eef1f6; } td:first-child, th:first-child { text-align: left; }
figure { margin: 1.2em 0 2em; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #333; margin-top: 0.3em; }
figcaption b { color: #000; } code { background: #f3f3f3; padding: 0 0.2em; }
ul.links { columns: 2; font-size: 0.9em; } .muted { color: #666; font-size: 0.9em; }
"""


def _inline(text):
    """Escapes ``text`` and renders `code` and **bold**."""
    out = html.escape(text)
    out = re.sub(r"`([^`]+)`", r"<code>\1</code>", out)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", out)


def table_cells(row):
    """The cells of one Markdown pipe-table row: split at each ``|`` that is not escaped, an
    escaped ``\\|`` (``tables.escape_cell``) read back as ``|``."""
    row = row.strip()
    row = row[1:] if row.startswith("|") else row
    row = row[:-1] if row.endswith("|") and not row.endswith("\\|") else row
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", row)]


def markdown_to_html(text):
    """The Markdown of the studies' reports as HTML: #-headings (one level down), pipe
    tables, "- " lists and paragraphs."""
    out, para, items, table = [], [], [], []

    def flush():
        if para:
            out.append(f"<p>{_inline(' '.join(para))}</p>")
            para.clear()
        if items:
            out.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in items) + "</ul>")
            items.clear()
        if table:
            rows = [r for r in table if not re.fullmatch(r"\|?[\s:|-]+\|?", r)]
            cells = [table_cells(r) for r in rows]
            head = "".join(f"<th>{_inline(c)}</th>" for c in cells[0])
            body = "".join(
                "<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in cells[1:]
            )
            out.append(
                f'<div class="table-box"><table><thead><tr>{head}</tr></thead>'
                f"<tbody>{body}</tbody></table></div>"
            )
            table.clear()

    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("|"):
            if not table:
                flush()
            table.append(stripped)
            continue
        if table:
            flush()
        m = re.match(r"^(#{1,5})\s+(.*)$", stripped)
        if m:
            flush()
            level = min(len(m.group(1)) + 1, 6)
            out.append(f"<h{level}>{_inline(m.group(2))}</h{level}>")
        elif stripped.startswith("- "):
            if para:
                flush()
            items.append(stripped[2:])
        elif not stripped:
            flush()
        elif items:
            items[-1] += " " + stripped
        else:
            para.append(stripped)
    flush()
    return "\n".join(out)


def write_index_page(folder, title, *, intro="", tables=(), figures=(), links=()):
    """Writes ``folder``/index.html; returns its path.

    Args:
        folder: the study folder (every path below is relative to it).
        title: the page's title.
        intro: a paragraph of plain text under the title (what made the folder).
        tables: (heading, Markdown text) pairs.
        figures: (path, caption) or (path, caption, title) in order; a missing file is
            listed as missing. A figure is named by its own title (``figure_label``: what is
            drawn over the plot, so the page and the plot never number it apart), one without
            a title "Figure N" by its place.
        links: (label, path) pairs: logs, the scenario, the specification.
    """
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title><style>{STYLE}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    if intro:
        parts.append(f'<p class="muted">{_inline(intro)}</p>')
    for heading, text in tables:
        parts.append(f"<h2>{html.escape(heading)}</h2>")
        parts.append(markdown_to_html(text))
    if figures:
        parts.append("<h2>Figures</h2>")
        for number, (path, caption, *title) in enumerate(figures, start=1):
            src = html.escape(path.replace(os.sep, "/"))
            if os.path.isfile(os.path.join(folder, path)):
                img = f'<a href="{src}"><img src="{src}" alt="{src}" loading="lazy"></a>'
            else:
                img = f"<p class='muted'>({src} is missing)</p>"
            label = figure_label(title[0]) if title and title[0] else f"Figure {number}"
            anchor = html.escape(re.sub(r"[^\w-]", "-", os.path.splitext(path)[0]))
            parts.append(
                f'<figure id="{anchor}">{img}<figcaption><b>{html.escape(label)}</b> '
                f"(<code>{src}</code>). {_inline(caption)}</figcaption></figure>"
            )
    if links:
        parts.append("<h2>Files</h2><ul class='links'>")
        for label, path in links:
            href = html.escape(path.replace(os.sep, "/"))
            parts.append(f'<li><a href="{href}">{html.escape(label)}</a></li>')
        parts.append("</ul>")
    parts.append("</body></html>\n")
    page = "\n".join(parts)
    path = os.path.join(folder, "index.html")
    atomic_write(path, lambda f: f.write(page))
    return path


def figure_label(title):
    """A figure's title as the page names it: its lines joined, matplotlib's ``$...$`` math
    as plain text (``$\\hat{H}$`` as H with a circumflex)."""
    text = "; ".join(line.strip() for line in str(title).splitlines() if line.strip())
    text = re.sub(r"\\hat\{(\w)\}", "\\1\u0302", text)
    return text.replace("$", "")


def captions_from(folder, pattern=r".*captions\.json$"):
    """(path relative to the study folder, caption, title or None) of every figure the
    caption files in ``folder`` (a study's figures folder) list: ``<prefix>_captions.json`` of
    reproduce ({"figures": [...]}, titles drawn over the plots) and ``captions.json`` of a
    campaign ([...])."""
    found = []
    if not os.path.isdir(folder):
        return found
    base = os.path.basename(os.path.normpath(folder))
    for name in sorted(os.listdir(folder)):
        if not re.match(pattern, name):
            continue
        try:
            data = json.loads(read_regular(os.path.join(folder, name), "captions", MAX_PART))
        except (OSError, ValueError):
            continue
        entries = data["figures"] if isinstance(data, dict) else data
        for e in entries:
            found.append((f"{base}/{e['file']}", e["caption"], e.get("title")))
    return found


def read_text(path):
    """The file's text, or "" when it is not there (or not a regular file: never blocks)."""
    try:
        return read_regular(path, "page part", MAX_PART).decode("utf-8", errors="replace")
    except (OSError, ValueError):
        return ""
