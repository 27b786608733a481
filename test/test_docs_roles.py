"""The ``{output}`` role's reductions, which put the build's numbers into the site's prose."""

import importlib.util
from pathlib import Path

import pytest

pytestmark = pytest.mark.quick

SPEC = importlib.util.spec_from_file_location(
    'multileg_docs', Path(__file__).resolve().parent.parent / 'docs' / '_ext' / 'multileg_docs.py')
multileg_docs = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(multileg_docs)


@pytest.fixture
def generated(tmp_path):
    """A ``_generated`` folder with one table: k = 3 f^2 at f = 1, 2, 4 (gait a), and two rows
    of gait b that fit no power law."""
    rows = ['offset,k,gait', '1,3,1', '2,12,1', '4,48,1', '1,5,2', '3,4,2']
    (tmp_path / 'boundary.csv').write_text('\n'.join(rows) + '\n')
    return tmp_path


def value(generated, text):
    return multileg_docs.output_value(generated, text)[1]


def test_a_power_law_is_fitted_to_the_rows_kept(generated):
    assert value(generated, 'boundary.csv k power-exponent offset where gait=1') == '2'
    assert value(generated, 'boundary.csv k power-prefactor offset where gait=1 as .3f') == \
        '3.000'
    assert float(value(generated, 'boundary.csv k power-misfit offset where gait=1')) < 1e-12
    # Gait b's two rows, 5 at 1 and 4 at 3, fit exactly; all five rows do not.
    assert float(value(generated, 'boundary.csv k power-misfit offset where gait=2')) < 1e-12
    assert float(value(generated, 'boundary.csv k power-misfit offset')) > 0.3


def test_at_largest_gives_a_column_where_another_is_largest(generated):
    assert value(generated, 'boundary.csv offset at-largest k') == '4'
    assert value(generated, 'boundary.csv offset at-largest k where gait=2') == '1'
    assert value(generated, 'boundary.csv k max where offset<=2 as .1f') == '12.0'


@pytest.mark.parametrize('text, message', [
    ('boundary.csv k power-exponent', 'takes a second column'),
    ('boundary.csv k power-exponent where gait=1', 'takes a second column'),
    ('boundary.csv k power-exponent speed', "no column 'speed'"),
    ('boundary.csv k power-exponent offset where gait=3', 'no row of boundary.csv meets gait=3'),
    ('boundary.csv k power-exponent offset gait=1', 'where CONDITION'),
    ('boundary.csv k fit offset', 'REDUCTION one of'),
])
def test_a_reduction_that_cannot_be_made_says_why(generated, text, message):
    with pytest.raises(ValueError, match=message):
        value(generated, text)


def test_a_power_law_of_a_value_that_is_not_positive_is_refused(generated):
    (generated / 'signed.csv').write_text('x,y\n1,1\n2,-1\n')
    with pytest.raises(ValueError, match='every value positive'):
        value(generated, 'signed.csv y power-exponent x')
