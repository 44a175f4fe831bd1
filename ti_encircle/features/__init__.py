"""The model's optional features, one folder each: config, spec, model, backend code, report, figures."""
