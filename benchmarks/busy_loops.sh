# Sourced by the benchmarks that also measure beside a busy machine (eval_under_load.sh,
# compare_torch.sh): start_busy N starts N single-threaded busy loops, stop_busy ends them.
# The caller traps EXIT with stop_busy so that no loop outlives it.
busy_pids=()
start_busy() {
  local b
  for ((b = 0; b < $1; ++b)); do
    bash -c 'while :; do :; done' &
    busy_pids+=($!)
  done
}
stop_busy() {
  kill ${busy_pids[@]+"${busy_pids[@]}"} 2>/dev/null || true
  busy_pids=()
}
