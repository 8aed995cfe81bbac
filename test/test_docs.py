"""The user guide and docs/: what they cite exists, the paper's map names real functions."""

import importlib
import os
import re

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOCS = ['README.md'] + [os.path.join('docs', f) for f in sorted(os.listdir(
    os.path.join(ROOT, 'docs'))) if f.endswith('.md')]
PACKAGE = os.path.join(ROOT, 'amphibious_planner')


def _read(rel):
    with open(os.path.join(ROOT, rel), encoding='utf-8') as f:
        return f.read()


@pytest.mark.parametrize('doc', DOCS)
def test_every_link_and_cited_file_exists(doc):
    text = _read(doc)
    base = os.path.dirname(os.path.join(ROOT, doc))
    for target in re.findall(r'\]\(([^)#\s]+)(?:#[^)]*)?\)', text):
        if '://' not in target:
            assert os.path.exists(os.path.normpath(os.path.join(base, target))), \
                f'{doc}: link to {target}, which is not in the repository'
    for path in re.findall(r'`((?:core|sim|nodes|tools)/[\w/]+\.py)`', text):
        assert os.path.exists(os.path.join(PACKAGE, path)), f'{doc}: {path} does not exist'
    for path in re.findall(r'`((?:config|docs|test|launch)/[\w./-]+\.(?:py|yaml|md|png))`',
                           text):
        assert os.path.exists(os.path.join(ROOT, path)) or \
            os.path.exists(os.path.join(PACKAGE, path)), f'{doc}: {path} does not exist'


def _sources():
    for top, _, files in os.walk(PACKAGE):
        for f in files:
            if f.endswith('.py'):
                yield os.path.join(top, f)


def test_no_dates_or_commit_hashes_in_the_docs_or_the_code():
    date = re.compile(r'\b20\d\d-\d\d-\d\d\b')
    commit = re.compile(r'\bcommit [0-9a-f]{7,40}\b')
    for doc in DOCS:
        text = _read(doc)
        assert not date.search(text) and not commit.search(text), doc
    for path in _sources():
        with open(path, encoding='utf-8') as f:
            text = f.read()
        assert not date.search(text) and not commit.search(text), path


def test_the_paper_map_names_functions_that_exist():
    text = _read(os.path.join('docs', 'paper.md'))
    rows = [r for r in text.splitlines() if r.startswith('| ') and '`core/' in r]
    assert len(rows) >= 15
    for eq in ('eq. 10', 'eq. 16', 'eq. 17', 'eq. 18', 'eq. 19', 'eqs. 20–21', 'eq. 22',
               'eq. 23'):
        assert any(r.startswith(f'| {eq} ') for r in rows), eq
    for row in rows:
        module = re.search(r'`core/(\w+)\.py`', row).group(1)
        mod = importlib.import_module(f'amphibious_planner.core.{module}')
        names = re.findall(r'`([A-Za-z_][\w.]*)`', row.split('`core/', 1)[1].split(':', 1)[1])
        assert names, row
        for name in names:
            obj = mod
            for part in name.split('.'):
                assert hasattr(obj, part), f'docs/paper.md: core/{module}.py has no {name}'
                obj = getattr(obj, part)
