"""MkDocs hook: links from a guide page to a repository file outside docs/.

The guide pages are read on GitHub too, where a link such as
``../robomodel/robots/urdf/README.md`` opens the file. The site holds only docs/, so
such a link would be broken there: it is shown as the file's path instead. A link to a
file that does not exist is left alone, so that the strict build still reports it.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

_LINK = re.compile(r"(?<!!)\[(?P<text>[^\]]+)\]\((?P<target>\.\./[^)\s#]+)(?P<anchor>#[^)\s]*)?\)")


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    docs = Path(config["docs_dir"]).resolve()
    root = Path(config["config_file_path"]).resolve().parent
    here = (docs / page.file.src_path).parent

    def replace(match: re.Match[str]) -> str:
        target = (here / match["target"]).resolve()
        if target.is_relative_to(docs) or not target.is_file() or not target.is_relative_to(root):
            return match[0]
        path = target.relative_to(root).as_posix()
        text = match["text"]
        return text if path in text else f"{text} (`{path}` in the repository)"

    return _LINK.sub(replace, markdown)
