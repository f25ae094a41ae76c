// interp_batch_stats: the batch counters of a force-field interpolator.
//
// A batch begins with a request accepted while no request is in flight and ends with the result
// that leaves none in flight (the controller sends its 4 or 5 requests of a sample back to back).
// batch_done_o pulses for one clock at its end; from then until the next batch begins the
// batch_* outputs hold its figures (while busy_o they count the running batch):
//   batch_clocks_o   clocks from the edge that accepts the first request up to and including the
//                    edge that registers the last result (one request of a 6-stage pipeline
//                    counts 6); saturates at its maximum
//   batch_requests_o requests in the batch
//   batch_clamps_o   requests of the batch whose position or force lay outside the table range
module interp_batch_stats #(
  parameter int CLOCK_BITS = 16,
  parameter int COUNT_BITS = 8,
  parameter int PENDING_BITS = 4  // > log2 of the most requests in flight
) (
  input  logic                  clk_i,
  input  logic                  rst_ni,
  input  logic                  accept_i,   // a request is accepted at this edge
  input  logic                  result_i,   // a result is registered at this edge
  input  logic                  clamped_i,  // ... and its request was clamped
  output logic                  busy_o,     // a batch is in progress
  output logic                  batch_done_o,
  output logic [CLOCK_BITS-1:0] batch_clocks_o,
  output logic [COUNT_BITS-1:0] batch_requests_o,
  output logic [COUNT_BITS-1:0] batch_clamps_o
);

  logic [PENDING_BITS-1:0] pending_d, pending_q;
  logic active_q, done;
  logic [CLOCK_BITS-1:0] clocks_q;
  logic [COUNT_BITS-1:0] requests_q, clamps_q;

  // requests in flight after this edge
  assign pending_d = pending_q + PENDING_BITS'(accept_i) - PENDING_BITS'(result_i);
  assign done = active_q && result_i && (pending_d == '0);

  always_ff @(posedge clk_i or negedge rst_ni) begin
    if (!rst_ni) begin
      pending_q <= '0;
      active_q <= 1'b0;
      clocks_q <= '0;
      requests_q <= '0;
      clamps_q <= '0;
      batch_done_o <= 1'b0;
    end else begin
      pending_q <= pending_d;
      batch_done_o <= done;
      if (!active_q) begin
        if (accept_i) begin  // a new batch: its first edge
          active_q <= 1'b1;
          clocks_q <= CLOCK_BITS'(1);
          requests_q <= COUNT_BITS'(1);
          clamps_q <= '0;
        end
      end else begin
        active_q <= !done;
        if (!(&clocks_q)) begin
          clocks_q <= clocks_q + 1'b1;
        end
        requests_q <= requests_q + COUNT_BITS'(accept_i);
        clamps_q <= clamps_q + COUNT_BITS'(result_i && clamped_i);
      end
    end
  end

  assign busy_o = active_q;
  assign batch_clocks_o = clocks_q;
  assign batch_requests_o = requests_q;
  assign batch_clamps_o = clamps_q;

endmodule
