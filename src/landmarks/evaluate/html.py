"""Markdown reports as self-contained HTML pages (the report and navigate stages)."""

from __future__ import annotations

import base64
import html
import re


def markdown_to_html(md: str, images: dict[str, bytes], title: str) -> str:
    """A small Markdown subset (headings, tables, paragraphs, images, lists) as one HTML page, images inline."""
    out, table = [], []

    def flush_table():
        if not table:
            return
        rows = [r.strip().strip("|").split("|") for r in table if not re.fullmatch(r"\|?[\s:|-]+\|?", r.strip())]
        head, body = rows[0], rows[1:]
        out.append("<table><thead><tr>" + "".join(f"<th>{html.escape(c.strip())}</th>" for c in head) + "</tr></thead><tbody>")
        out.extend("<tr>" + "".join(f"<td>{html.escape(c.strip())}</td>" for c in r) + "</tr>" for r in body)
        out.append("</tbody></table>")
        table.clear()

    for line in md.splitlines():
        if line.startswith("|"):
            table.append(line)
            continue
        flush_table()
        if m := re.fullmatch(r"(#+) (.*)", line):
            level = len(m.group(1))
            out.append(f"<h{level}>{html.escape(m.group(2))}</h{level}>")
        elif m := re.fullmatch(r"!\[(.*)\]\((.*)\)", line):
            data = images.get(m.group(2))
            src = f"data:image/png;base64,{base64.b64encode(data).decode()}" if data else html.escape(m.group(2))
            out.append(f'<p><img alt="{html.escape(m.group(1))}" src="{src}" style="max-width:100%"></p>')
        elif line.startswith("- "):
            out.append(f"<ul><li>{html.escape(line[2:])}</li></ul>")
        elif line.strip():
            out.append(f"<p>{html.escape(line)}</p>")
    flush_table()
    style = "body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}"
    return f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title><style>{style}</style></head><body>\n" + "\n".join(out) + "\n</body></html>\n"
