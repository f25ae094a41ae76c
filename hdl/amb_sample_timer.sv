// amb_sample_timer: the controller's sample clock, one tick every SAMPLE_CLOCKS clocks
// (Ts = 50 us at 100 MHz = 5000 clocks, section VI-B).
//
//   count_q   0, 1, ..., SAMPLE_CLOCKS-1, 0, ... while enable_i is high; held at 0 while it is low
//   tick_o    high in the clock whose edge starts a sample: enable_i && count_q == 0, so the first
//             tick is the first clock edge after enable_i rises, then one every SAMPLE_CLOCKS
//
// Idle skip (for a bench that jumps over idle clocks): an edge with skip_i high and
// idle_i high counts as 1 + s clocks for the timer, s = min(skip_clocks_i, skippable_o).
// skippable_o is the number of clocks that may be jumped at this edge without passing a tick:
// SAMPLE_CLOCKS - 1 - count_q when enabled, idle and not a tick clock, else 0. After the
// largest jump the next edge is a tick. Everything else in the controller holds its value in
// idle clocks, so a jump is exactly equivalent to the same number of single clocks.
module amb_sample_timer #(
  parameter int SAMPLE_CLOCKS = amb_pkg::SampleClocks,
  localparam int TimerBits = $clog2(SAMPLE_CLOCKS + 1)
) (
  input  logic                 clk_i,
  input  logic                 rst_ni,
  input  logic                 enable_i,
  input  logic                 idle_i,          // the controller has no work pending
  input  logic                 skip_i,
  input  logic [TimerBits-1:0] skip_clocks_i,
  output logic                 tick_o,
  output logic [TimerBits-1:0] count_o,
  output logic [TimerBits-1:0] skippable_o
);

  localparam logic [TimerBits-1:0] Last = TimerBits'(SAMPLE_CLOCKS - 1);

  // remaining_q = Last - count_q, kept as a register of its own so that no edge subtracts, compares
  // and adds in series (the 100 MHz path): a jump of s < remaining_q clocks lands at
  // count_q + 1 + s <= Last, one of s >= remaining_q at the next tick (count 0), as a plain clock
  // at Last does.
  logic [TimerBits-1:0] count_q, count_d, remaining_q, remaining_d, skip_clocks;
  logic                 skip_now, wrap;

  assign tick_o      = enable_i && (count_q == '0);
  assign skip_now    = skip_i && enable_i && idle_i && !tick_o;
  assign skippable_o = (enable_i && idle_i && !tick_o) ? remaining_q : '0;
  assign skip_clocks = skip_now ? skip_clocks_i : '0;
  assign wrap        = (count_q == Last) || (skip_now && (skip_clocks_i >= remaining_q));
  assign count_d     = (!enable_i || wrap) ? '0 : count_q + skip_clocks + 1'b1;
  assign remaining_d = (!enable_i || wrap) ? Last : remaining_q - skip_clocks - 1'b1;

  always_ff @(posedge clk_i or negedge rst_ni) begin
    if (!rst_ni) begin
      count_q     <= '0;
      remaining_q <= Last;
    end else begin
      count_q     <= count_d;
      remaining_q <= remaining_d;
    end
  end

  assign count_o = count_q;

endmodule
