"""The ParaView plugin, shipped in the wheel as ``fvfviz.paraview_plugin``.

Load :data:`PLUGIN` in ParaView (Tools → Manage Plugins → Load New) or with
``LoadPlugin(str(PLUGIN), ns=globals())`` in pvpython; ``fvfviz plugin`` prints its path.
"""

from pathlib import Path

PLUGIN = Path(__file__).with_name("fvfviz_paraview.py")
