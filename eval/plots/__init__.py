"""Report plots (matplotlib, Agg backend, PNG): one sample's BEV and front camera, and collision rates by source.

    bev             the BEV panel: GT and predicted map and agents, the raw and filtered plans
    camera          the front camera panel with the plans drawn on the ground
    sample_figure   both panels in one PNG per chosen sample
    collision_bars  a bar chart of collision rates by plan source
    save            writing a figure under a temporary name, then renaming it
"""
