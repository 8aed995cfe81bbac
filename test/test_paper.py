"""The ``paper`` report: every case, every hybrid run, every figure, the right outcomes."""

import os
import re
import subprocess
import sys


def test_paper_report_reproduces_section_5(tmp_path):
    out = subprocess.run([sys.executable, '-m', 'amphibious_planner.tools.paper',
                          '--out', str(tmp_path)], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    md = (tmp_path / 'report.md').read_text()
    rows = [ln for ln in md.splitlines() if re.match(r'^\| [1-5] \| Figure', ln)]
    assert len(rows) == 10
    for row in rows:
        cells = [c.strip() for c in row.strip('|').split('|')]
        case, method, reached = cells[0], cells[3], cells[4]
        expect = 'yes' if (case == '1' or method == 'improved') else '**no**'
        assert reached == expect, row
        if case == '1':
            assert cells[6] == '14.1421'
    hybrid = [ln for ln in md.splitlines() if re.match(r'^\| group [12]', ln)]
    assert len(hybrid) == 4
    for row in hybrid:
        cells = [c.strip() for c in row.strip('|').split('|')]
        assert cells[3] == 'yes' and cells[4] == 'False', row
    for image in re.findall(r'!\[[^]]*\]\(([^)]+)\)', md):
        assert os.path.getsize(tmp_path / image) > 20_000, image
    assert len(re.findall(r'!\[', md)) == 9
    assert 'How the paper was read' in md
