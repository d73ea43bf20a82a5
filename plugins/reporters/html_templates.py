"""Jinja2 templates of the HTML reports: self-contained pages (inline style, no scripts, no
fonts or files from elsewhere), readable offline."""

STYLE = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1200px; padding: 0 1em;
       color: #222; line-height: 1.4; }
h1 { margin-bottom: 0.2em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; }
.verdict { font-size: 1.3em; padding: 0.6em 1em; border-radius: 6px; background: #eef3f8;
           border-left: 6px solid #2166ac; }
.verdict.mixed, .verdict.degenerate { background: #fbeee6; border-left-color: #b2182b; }
.failed { background: #fde8e8; border-left: 6px solid #c00; padding: 0.6em 1em; }
table { border-collapse: collapse; margin: 0.4em 0 1em 0; font-size: 0.92em; }
th, td { border: 1px solid #ddd; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #f4f4f4; } td.num { text-align: right; font-family: monospace; }
.sections { display: flex; flex-wrap: wrap; gap: 0 2em; }
figure { margin: 1em 0 2em 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { color: #555; font-size: 0.9em; }
pre { background: #f7f7f7; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
.muted { color: #777; }
"""

CASE_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>{{ name }}: stressgeo report</title>
<style>{{ style }}</style></head>
<body>
<h1>{{ name }}</h1>
{% if description %}<p class="muted">{{ description }}</p>{% endif %}
{% if failed %}<div class="failed" id="status">run failed: {{ error }}</div>{% endif %}
{% if verdict %}
<div class="verdict {{ verdict }}" id="verdict">verdict: <strong>{{ verdict }}</strong></div>
<h3>basis</h3>
<ul id="basis">{% for r in reasons %}<li>{{ r }}</li>{% endfor %}</ul>
{% endif %}
<p>files: {% for f in files %}<a href="{{ f }}">{{ f }}</a>
{%- if not loop.last %}, {% endif %}{% endfor %}</p>
{% if figures %}<h2>figures</h2>
{% for f in figures %}<figure id="fig-{{ f.name }}"><img src="{{ f.file }}" alt="{{ f.caption }}">
<figcaption>{{ f.file }}: {{ f.caption }}</figcaption></figure>
{% endfor %}{% endif %}
<h2>numbers (report.json)</h2>
<div class="sections">
{% for s in sections %}<div><h3>{{ s.title }}</h3>
<table>{% for k, v, num in s.rows %}<tr><th>{{ k }}</th>
<td{% if num %} class="num"{% endif %}>{{ v }}</td></tr>
{% endfor %}</table>
{% for t in s.tables %}<p class="muted">{{ t.title }}</p>
<table><tr>{% for c in t.columns %}<th>{{ c }}</th>{% endfor %}</tr>
{% for row in t.rows %}<tr>{% for v in row %}<td class="num">{{ v }}</td>{% endfor %}</tr>
{% endfor %}</table>{% endfor %}</div>
{% endfor %}</div>
<h2>case file</h2>
{% if case_text %}<pre id="case-file">{{ case_text }}</pre>
{% else %}<p class="muted">not available</p>{% endif %}
<p class="muted">stressgeo {{ version }}</p>
</body></html>
"""

INDEX_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>{{ title }}: stressgeo runs</title>
<style>{{ style }}</style></head>
<body>
<h1>{{ title }}</h1>
<p>{{ runs|length }} run(s); {{ failed }} failed.</p>
<table id="runs"><tr>{% for c in columns %}<th>{{ c }}</th>{% endfor %}</tr>
{% for r in runs %}<tr><td><a href="{{ r.link }}">{{ r.name }}</a></td>
<td>{{ r.status }}</td><td class="verdict-cell">{{ r.verdict }}</td>
{% for v in r.cells %}<td class="num">{{ v }}</td>{% endfor %}</tr>
{% endfor %}</table>
</body></html>
"""
