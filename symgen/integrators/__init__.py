"""The integration schemes: each declared once (registry.py), with its order, stages,
capabilities and cost formula; the C implementations live in templates/."""
