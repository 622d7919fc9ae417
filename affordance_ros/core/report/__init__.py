"""The run report: a small Markdown/HTML document builder (`doc`) and the range-image scene
figure (`scene_figure`)."""
