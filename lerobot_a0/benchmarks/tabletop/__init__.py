"""The a0_tabletop benchmark: the closed loop (`lerobot-a0-closed-loop`) and the datasets, metric and
pictures only it uses (`lerobot-a0-record`, `lerobot-a0-pointing`, grounding, task pictures)."""
