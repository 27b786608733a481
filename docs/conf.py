"""Sphinx configuration of the multileg_ros documentation (as rosdoc2 builds a ROS Python
package: Sphinx, autodoc, MyST pages).  The build needs no network: no intersphinx."""

from pathlib import Path
import sys
import xml.etree.ElementTree as ElementTree

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / '_ext'))
sys.path.insert(0, str(DOCS.parent))

project = 'multileg_ros'
release = version = ElementTree.parse(DOCS.parent / 'package.xml').getroot().findtext('version')
copyright = 'multileg_ros maintainers, Apache-2.0'

extensions = [
    'sphinx.ext.autodoc',
    'sphinx.ext.doctest',
    'numpydoc',
    'myst_parser',
    'multileg_docs',
]
source_suffix = {'.rst': 'restructuredtext', '.md': 'markdown'}
exclude_patterns = ['_build', '_generated']
myst_enable_extensions = ['dollarmath']
myst_heading_anchors = 3
# Quotes stay as typed: parameter values and descriptions read as in the code.
smartquotes = False

autodoc_member_order = 'bysource'
autodoc_default_options = {'members': True}
numpydoc_show_class_members = False
numpydoc_xref_param_type = False
numpydoc_validation_checks = set()

html_theme = 'sphinx_rtd_theme'
html_title = f'multileg_ros {release}'
html_static_path = []
