# pom_agent --config FILE: where the LLM and the tool server are (docs/agent.md lists every key).
llm:
  base_url: http://127.0.0.1:8000/v1   # POST {base_url}/chat/completions; required
  model: gpt-4o                         # the "model" field sent
  api_key_env: OPENAI_API_KEY           # bearer key from this variable (unset: no header)
  timeout_s: 60                         # per request: connect, send, the whole reply
  max_retries: 3                        # after connection errors, timeouts, 429 and 5xx
  backoff_s: 0.5                        # waits 0.5, 1, 2 s (or Retry-After when longer)
tool_server:
  url: http://127.0.0.1:8765
  token_env: POM_TOOL_TOKEN             # bearer token from this variable (unset: none)
max_iterations: 100                     # the paper's agent limit
