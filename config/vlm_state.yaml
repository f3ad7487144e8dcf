# pom_vlm_state: the VLM-based memory update of Appendix D (docs/algorithms.md, D).
# Every key is checked; flags (--backend, ...) win over these.
#   build/bin/pom_vlm_state --config config/vlm_state.yaml --domain 7
# backend rules: association and STATE by the built-in rules; vlm: by the VLM below over the
# narration's frame with an id marker on each candidate (then vlm.base_url is required).
backend: rules
resend_ms: 1500        # an update not acked after this is sent again
frame_keep_s: 3.0      # with a VLM: seconds of pom/frame kept to find a narration's frame
max_frames: 90         # and at most this many frames
frame_match_s: 0.5     # no frame of the narration's id: the nearest one within this
frame_wait_ms: 1000    # a narration waits this long for its frame, then the rules decide
max_image_width: 640   # the marked frame is scaled down to this width before it is sent
# The object nouns of a narration: an OpenAI-compatible chat endpoint asked for a JSON list
# (docs/agent.md for the keys). Empty base_url: the built-in parser.
llm:
  base_url: ""
  model: ""
  api_key_env: OPENAI_API_KEY
  timeout_s: 30
  max_retries: 2
# The VLM: association and STATE (backend vlm) and the validation of the agent's own actions
# (whenever it is set). Empty base_url: none; the agent's actions are taken as successful.
vlm:
  base_url: ""
  model: ""
  api_key_env: OPENAI_API_KEY
  timeout_s: 60
  max_retries: 2
