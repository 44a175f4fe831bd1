"""The model's optional features, one folder each: config section, spec, model, report, figures and backend code."""
