"""A tiny document model rendered to both Markdown and self-contained HTML (no Markdown
library needed): headings, paragraphs with **bold** / `code`, tables, images and a side-by-side
row. Images are copied into <out>/figures/ and referenced relatively from the Markdown; the HTML
embeds them (base64) unless told otherwise, so report.html is one file to open or mail."""

from __future__ import annotations

import base64
import html
import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path

_CSS = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 2em auto;
       max-width: 1250px; padding: 0 1em; color: #222; line-height: 1.4; }
h1 { border-bottom: 2px solid #444; } h2 { border-bottom: 1px solid #bbb; margin-top: 1.8em; }
table { border-collapse: collapse; margin: 0.6em 0 1em 0; font-size: 0.86em; }
th, td { border: 1px solid #ccc; padding: 3px 7px; text-align: left; vertical-align: top; }
th { background: #f0f0f0; } tr:nth-child(even) td { background: #fafafa; }
caption { caption-side: top; text-align: left; font-weight: bold; padding: 3px 0; }
code { background: #f3f3f3; padding: 0 3px; font-size: 0.92em; }
figure { margin: 0.5em 0; } figcaption { font-size: 0.85em; color: #555; }
img { max-width: 100%; border: 1px solid #ddd; }
.row { display: flex; gap: 1.5em; align-items: flex-start; flex-wrap: wrap; }
.row > div { flex: 1 1 480px; min-width: 0; overflow-x: auto; }
.notrun { color: #a33; font-style: italic; }
"""


def _inline_html(text: str) -> str:
    out = html.escape(str(text))
    out = re.sub(r"`([^`]+)`", r"<code>\1</code>", out)
    out = re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", out)
    return out


def _cell_md(v) -> str:
    return str(v).replace("|", "\\|").replace("\n", " ")


@dataclass
class Doc:
    """Blocks in order; render with to_markdown() / to_html()."""

    out_dir: Path
    blocks: list = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)

    # -- building
    def heading(self, level: int, text: str) -> Doc:
        self.blocks.append(("h", level, text))
        return self

    def para(self, text: str) -> Doc:
        self.blocks.append(("p", text))
        return self

    def not_run(self, what: str) -> Doc:
        self.blocks.append(("notrun", f"{what}: not run."))
        return self

    def bullets(self, items: list[str]) -> Doc:
        self.blocks.append(("ul", list(items)))
        return self

    def table(self, header: list, rows: list[list], caption: str = "") -> Doc:
        self.blocks.append(("table", [str(h) for h in header],
                            [[("" if v is None else v) for v in r] for r in rows], caption))
        return self

    def image(self, src: str | Path, caption: str = "", name: str | None = None) -> Doc:
        """Copy `src` into figures/ (as `name`) and show it; a missing file -> not run."""
        src = Path(src)
        if not src.is_file():
            return self.not_run(caption or src.name)
        dest_dir = self.out_dir / "figures"
        dest_dir.mkdir(parents=True, exist_ok=True)
        dest = dest_dir / (name or src.name)
        if src.resolve() != dest.resolve():
            shutil.copyfile(src, dest)
        self.figures.append(dest)
        self.blocks.append(("img", dest, caption))
        return self

    def row(self, *docs: Doc) -> Doc:
        """Side by side in HTML, one after the other in Markdown. Sub-docs share out_dir."""
        for d in docs:
            self.figures.extend(d.figures)
        self.blocks.append(("row", list(docs)))
        return self

    def sub(self) -> Doc:
        return Doc(self.out_dir)

    # -- rendering
    def to_markdown(self) -> str:
        out: list[str] = []
        for b in self.blocks:
            kind = b[0]
            if kind == "h":
                out += ["#" * b[1] + " " + b[2], ""]
            elif kind == "p":
                out += [b[1], ""]
            elif kind == "notrun":
                out += [f"*{b[1]}*", ""]
            elif kind == "ul":
                out += [f"- {x}" for x in b[1]] + [""]
            elif kind == "table":
                _, header, rows, caption = b
                if caption:
                    out += [f"**{caption}**", ""]
                out.append("| " + " | ".join(_cell_md(h) for h in header) + " |")
                out.append("|" + "---|" * len(header))
                out += ["| " + " | ".join(_cell_md(v) for v in r) + " |" for r in rows]
                out.append("")
            elif kind == "img":
                rel = b[1].relative_to(self.out_dir).as_posix()
                alt = b[2].replace("[", "(").replace("]", ")")
                out += [f"![{alt}]({rel})", ""]
                if b[2]:
                    out += [f"*{b[2]}*", ""]
            elif kind == "row":
                for d in b[1]:
                    out.append(d.to_markdown())
        return "\n".join(out)

    def _html_body(self, embed: bool) -> str:
        out: list[str] = []
        for b in self.blocks:
            kind = b[0]
            if kind == "h":
                anchor = re.sub(r"[^a-z0-9]+", "-", b[2].lower()).strip("-")
                out.append(f'<h{b[1]} id="{anchor}">{_inline_html(b[2])}</h{b[1]}>')
            elif kind == "p":
                out.append(f"<p>{_inline_html(b[1])}</p>")
            elif kind == "notrun":
                out.append(f'<p class="notrun">{_inline_html(b[1])}</p>')
            elif kind == "ul":
                out.append("<ul>" + "".join(f"<li>{_inline_html(x)}</li>" for x in b[1])
                           + "</ul>")
            elif kind == "table":
                _, header, rows, caption = b
                t = ["<table>"]
                if caption:
                    t.append(f"<caption>{_inline_html(caption)}</caption>")
                t.append("<tr>" + "".join(f"<th>{_inline_html(h)}</th>" for h in header)
                         + "</tr>")
                t += ["<tr>" + "".join(f"<td>{_inline_html(v)}</td>" for v in r) + "</tr>"
                      for r in rows]
                t.append("</table>")
                out.append("\n".join(t))
            elif kind == "img":
                if embed:
                    data = base64.b64encode(b[1].read_bytes()).decode("ascii")
                    src = f"data:image/png;base64,{data}"
                else:
                    src = html.escape(b[1].relative_to(self.out_dir).as_posix())
                cap = f"<figcaption>{_inline_html(b[2])}</figcaption>" if b[2] else ""
                out.append(f'<figure><img src="{src}" alt="{html.escape(b[2])}">{cap}'
                           f"</figure>")
            elif kind == "row":
                out.append('<div class="row">' + "".join(
                    f"<div>{d._html_body(embed)}</div>" for d in b[1]) + "</div>")
        return "\n".join(out)

    def to_html(self, title: str, embed_images: bool = True) -> str:
        return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
                f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>\n"
                f"{self._html_body(embed_images)}\n</body></html>\n")
