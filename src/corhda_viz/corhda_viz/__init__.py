"""CORHDA visualisation: TF, RViz markers, URDFs, the Foxglove live view, bag_view."""
