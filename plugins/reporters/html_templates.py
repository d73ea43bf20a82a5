"""Jinja2 templates of the HTML reports: self-contained pages (inline style, no scripts, no
fonts or files from elsewhere), readable offline. A case page reads top to bottom as a
referee would: the verdict and its reasons, the key numbers, the figures, the files."""

STYLE = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1200px; padding: 0 1em;
       color: #222; line-height: 1.4; }
h1 { margin-bottom: 0.2em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; }
h3 { margin: 0.8em 0 0.3em 0; font-size: 1.02em; }
.verdict { font-size: 1.3em; padding: 0.6em 1em; border-radius: 6px; background: #eef3f8;
           border-left: 6px solid #2166ac; }
.verdict.mixed, .verdict.degenerate { background: #fbeee6; border-left-color: #b2182b; }
.failed { background: #fde8e8; border-left: 6px solid #c00; padding: 0.6em 1em; }
.wide { max-width: 100%; overflow-x: auto; }
table { border-collapse: collapse; margin: 0.3em 0 0.8em 0; font-size: 0.9em; }
th, td { border: 1px solid #ddd; padding: 0.2em 0.5em; text-align: left; vertical-align: top; }
th { background: #f4f4f4; font-weight: normal; overflow-wrap: anywhere; }
td.num { text-align: right; font-family: monospace; white-space: nowrap; }
.sections { display: grid; grid-template-columns: repeat(auto-fill, minmax(340px, 1fr));
            gap: 0 1.5em; }
.sections > div { min-width: 0; }
figure { margin: 1em 0 2em 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { color: #555; font-size: 0.9em; }
pre { background: #f7f7f7; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
.muted { color: #777; }
"""

TABLE = """{% macro rows_table(rows) %}<table>{% for k, v, num in rows %}<tr><th>{{ k }}</th>
<td{% if num %} class="num"{% endif %}>{{ v }}</td></tr>
{% endfor %}</table>{% endmacro %}
{% macro record_table(t) %}<p class="muted">{{ t.title }}</p><div class="wide">
<table class="records"><tr>{% for c in t.columns %}<th>{{ c }}</th>{% endfor %}</tr>
{% for row in t.rows %}<tr>{% for v, num in row %}<td{% if num %} class="num"{% endif %}>
{{- v }}</td>{% endfor %}</tr>
{% endfor %}</table></div>{% if t.note %}<p class="muted">{{ t.note }}</p>{% endif %}
{% endmacro %}"""

CASE_PAGE = TABLE + """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>{{ name }}: stressgeo report</title>
<style>{{ style }}</style></head>
<body>
<h1>{{ name }}</h1>
{% if description %}<p class="muted">{{ description }}</p>{% endif %}
{% if failed %}<div class="failed" id="status">run failed: {{ error }}</div>{% endif %}
{% if verdict %}
<div class="verdict {{ verdict }}" id="verdict">verdict: <strong>{{ verdict }}</strong></div>
<h3>why</h3>
<ul id="basis">{% for r in reasons %}<li>{{ r }}</li>{% endfor %}</ul>
{% for b in verdict_blocks %}<h3>{{ b.title }}</h3>{{ rows_table(b.rows) }}
{% for t in b.tables %}{{ record_table(t) }}{% endfor %}{% endfor %}
{% endif %}
<p id="files">files: {% for f in files %}<a href="{{ f }}">{{ f }}</a>
{%- if not loop.last %}, {% endif %}{% endfor %}
{%- if "report.json" in files %} (every number of the run is in report.json){% endif %}</p>
<h2>key numbers</h2>
<div class="sections" id="numbers">
{% for s in sections %}<div class="section" id="sec-{{ s.key }}"><h3>{{ s.title }}</h3>
{% if s.rows %}{{ rows_table(s.rows) }}{% endif %}
{% for t in s.tables %}{{ record_table(t) }}{% endfor %}</div>
{% endfor %}</div>
{% if figures %}<h2>figures</h2>
{% for f in figures %}<figure id="fig-{{ f.name }}"><img src="{{ f.file }}" alt="{{ f.caption }}">
<figcaption>{{ f.file }}: {{ f.caption }}</figcaption></figure>
{% endfor %}{% endif %}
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
<p>{{ runs|length }} run(s); {{ failed }} failed. Each row is one output folder.</p>
<div class="wide"><table id="runs"><tr>{% for c in columns %}<th>{{ c }}</th>{% endfor %}</tr>
{% for r in runs %}<tr><td><a href="{{ r.link }}">{{ r.folder }}</a></td><td>{{ r.name }}</td>
<td>{{ r.status }}</td><td class="verdict-cell">{{ r.verdict }}</td>
{% for v in r.cells %}<td class="num">{{ v }}</td>{% endfor %}</tr>
{% endfor %}</table></div>
</body></html>
"""
