"""The parts of `hintbench serve-baseline`: one module per wire protocol (`openai_wire`,
`anthropic_wire`, `gemini_wire`), what they share (`wire`), and fault injection (`faults`).
The HTTP server itself is `benchmark.providers.baseline_server`."""
