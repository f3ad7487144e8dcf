# pom_tool_server: the perception tools over HTTP/JSON and pom/tool_request (docs/tools.md).
# Every key is checked; flags (--port, --store, ...) win over these.
bind: 127.0.0.1          # loopback only; another address serves the network (set token_env)
port: 8765               # 0 = any free port (written to --port-file)
token_env: ""            # environment variable holding a bearer token clients must send
http_threads: 8          # concurrent HTTP requests
max_body_bytes: 1048576  # larger requests get 413
max_rows: 1000           # query_db: rows returned at most (a note marks the cut)
max_query_seconds: 2.0   # query_db: the statement is interrupted after this
include_tentative: false # tools also list unconfirmed (tentative) objects
# Text side of retrieval. type none: the built-in matcher (categories, colour names, rooms);
# onnx_clip_text: CLIP's text tower prepared for OpenCV DNN (docs/models.md); `name` must be the
# feature model name of the OBJ / CTX image encoder (features.obj in memory.yaml).
text:
  type: none
# The VLM of frame_vqa / object_vqa: any OpenAI-compatible chat-completions endpoint
# (docs/agent.md). Empty base_url: the VQA tools answer from the memory what they can.
vlm:
  base_url: ""
  model: ""
  api_key_env: OPENAI_API_KEY
  timeout_s: 60
  max_retries: 3
