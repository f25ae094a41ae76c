// amb_compensation: the inverse nonlinearity compensation of the controller (section V-B, Fig. 3)
// between the MAC engine's output rows and the DAC: per bearing axis j the force reference
// F_r[j] (engine output j) and the estimated bearing position x_b[j] (engine output 4 + j) go to
// the force-field interpolator, whose current i_c[j] = i(F_r, x_b) (Fig. 4) is the axis' DAC word.
//
// The engine writes its output rows in the order the compiler chose (longest first), so the words
// are collected as they come (one register each); axis j is selected as soon as both of its
// words are in, the lowest such axis first, and its two words go into the request stage (one
// register set: axis, F_r, x_b), which the interpolator takes when its req_ready_o allows; the
// stage is refilled in the clock it is taken. The stage keeps the axis select and the 4-way word
// mux out of the interpolator's input clamp: both start at registers (100 MHz on ECP5).
// Results come back in request order with their axis as the tag.
//
// Timing (the golden model amb::golden::ControllerModel follows it edge by edge):
//   edge e      the engine writes output row o (out_valid_i is high in the clock after e)
//   edge e + 1  the word is registered here; the pair of its axis may now be complete
//   edge s      the pair goes into the request stage (s >= e + 2 of the pair's later word, the
//               stage empty or taken at s)
//   edge a      the interpolator accepts the stage (a >= s + 1, req_ready permitting)
//   edge r      the interpolator registers the result (bilinear r = a + 8, quadratic r = a + 9)
//   edge r + 1  the controller writes the DAC register (res_valid_o is high before this edge)
// settled_o: no complete pair left to request, the stage empty, no request in flight apart from the result
// being delivered in this clock (and no output word arriving in it): the compensation of the
// sample is over at this edge once the engine has finished.
//
// INTERP_QUADRATIC = 0: sum of areas (interp_bilinear, the default: 9/17 clocks in the paper);
// 1: piecewise 2nd-order surfaces (interp_quadratic).
module amb_compensation #(
  parameter int INTERP_QUADRATIC = 0,
  parameter BILINEAR_TABLE_DIR = "interp/bilinear",
  parameter QUADRATIC_TABLE_DIR = "interp/quadratic",
  parameter int OUT_INDEX_BITS = 6,
  localparam int Axes = amb_pkg::Axes,
  localparam int VarBits = amb_pkg::VariableBits,
  localparam int TagBits = 2
) (
  input  logic                      clk_i,
  input  logic                      rst_ni,
  input  logic                      clear_i,       // a new sample starts at this edge
  // engine output rows (only while the compensation of this sample is on)
  input  logic                      out_valid_i,
  input  logic [OUT_INDEX_BITS-1:0] out_index_i,
  input  logic [VarBits-1:0]        out_word_i,
  // interpolated currents, one clock each
  output logic                      res_valid_o,
  output logic [TagBits-1:0]        res_axis_o,
  output logic [VarBits-1:0]        res_current_o,
  output logic                      res_saturated_o,
  output logic                      res_clamped_o,
  output logic                      settled_o,
  output logic                      busy_o         // a request is in flight
);

  logic [VarBits-1:0] force_q [Axes];
  logic [VarBits-1:0] position_q [Axes];
  logic [Axes-1:0]    have_force_q, have_position_q, issued_q;
  logic [2:0]         in_flight_q;

  // ---- the next request: the lowest axis with both words in and not yet requested -------------
  // The flags are set through one-hot masks, not by a variable bit index (issued_q[sel_axis]):
  // Yosys builds an indexed bit write from 32-bit index arithmetic, a carry chain.
  logic [Axes-1:0]    ready_axes, sel_onehot;
  logic [TagBits-1:0] sel_axis;
  logic               sel_valid, req_ready, load, accept;

  assign ready_axes = have_force_q & have_position_q & ~issued_q;
  assign sel_valid  = |ready_axes;
  always_comb begin
    sel_axis   = '0;
    sel_onehot = '0;
    for (int j = Axes - 1; j >= 0; j--) begin
      if (ready_axes[j]) begin
        sel_axis   = TagBits'(j);
        sel_onehot = Axes'(1) << j;
      end
    end
  end

  // ---- the request stage ---------------------------------------------------------------------
  logic               stage_valid_q;
  logic [TagBits-1:0] stage_axis_q;
  logic [VarBits-1:0] stage_force_q, stage_position_q;

  assign accept = stage_valid_q && req_ready;                  // the interpolator takes the stage
  assign load   = sel_valid && (!stage_valid_q || req_ready);  // the stage is (re)filled

  // ---- the interpolator ----------------------------------------------------------------------
  logic        interp_busy, interp_batch_done;
  logic [15:0] interp_batch_clocks;
  logic [7:0]  interp_batch_requests, interp_batch_clamps;

  if (INTERP_QUADRATIC != 0) begin : g_quadratic
    interp_quadratic #(
      .TABLE_DIR        (QUADRATIC_TABLE_DIR),
      .TAG_BITS         (TagBits)
    ) u_interp (
      .clk_i            (clk_i),
      .rst_ni           (rst_ni),
      .req_valid_i      (stage_valid_q),
      .req_ready_o      (req_ready),
      .req_position_i   (stage_position_q),
      .req_force_i      (stage_force_q),
      .req_tag_i        (stage_axis_q),
      .res_valid_o      (res_valid_o),
      .res_current_o    (res_current_o),
      .res_clamped_o    (res_clamped_o),
      .res_saturated_o  (res_saturated_o),
      .res_tag_o        (res_axis_o),
      .busy_o           (interp_busy),
      .batch_done_o     (interp_batch_done),
      .batch_clocks_o   (interp_batch_clocks),
      .batch_requests_o (interp_batch_requests),
      .batch_clamps_o   (interp_batch_clamps)
    );
  end else begin : g_bilinear
    interp_bilinear #(
      .TABLE_DIR        (BILINEAR_TABLE_DIR),
      .TAG_BITS         (TagBits)
    ) u_interp (
      .clk_i            (clk_i),
      .rst_ni           (rst_ni),
      .req_valid_i      (stage_valid_q),
      .req_ready_o      (req_ready),
      .req_position_i   (stage_position_q),
      .req_force_i      (stage_force_q),
      .req_tag_i        (stage_axis_q),
      .res_valid_o      (res_valid_o),
      .res_current_o    (res_current_o),
      .res_clamped_o    (res_clamped_o),
      .res_saturated_o  (res_saturated_o),
      .res_tag_o        (res_axis_o),
      .busy_o           (interp_busy),
      .batch_done_o     (interp_batch_done),
      .batch_clocks_o   (interp_batch_clocks),
      .batch_requests_o (interp_batch_requests),
      .batch_clamps_o   (interp_batch_clamps)
    );
  end

  // The controller measures its own per-sample figures; the interpolator's batch counters are
  // left to its own tests.
  logic unused_batch;
  assign unused_batch = ^{interp_batch_done, interp_batch_clocks, interp_batch_requests,
                          interp_batch_clamps};

  // ---- word collection -----------------------------------------------------------------------
  logic is_force, is_position;
  logic [1:0] out_axis;
  logic [Axes-1:0] out_onehot;
  assign out_axis    = out_index_i[1:0];
  always_comb begin
    out_onehot = '0;
    for (int j = 0; j < Axes; j++) begin
      out_onehot[j] = (out_axis == 2'(j));
    end
  end
  assign is_force    = out_valid_i && (out_index_i < OUT_INDEX_BITS'(Axes));
  assign is_position = out_valid_i && (out_index_i >= OUT_INDEX_BITS'(Axes))
                       && (out_index_i < OUT_INDEX_BITS'(2 * Axes));

  always_ff @(posedge clk_i or negedge rst_ni) begin
    if (!rst_ni) begin
      have_force_q    <= '0;
      have_position_q <= '0;
      issued_q        <= '0;
      stage_valid_q   <= 1'b0;
      in_flight_q     <= '0;
    end else begin
      if (clear_i) begin
        have_force_q    <= '0;
        have_position_q <= '0;
        issued_q        <= '0;
        stage_valid_q   <= 1'b0;
      end else begin
        if (is_force) begin
          have_force_q <= have_force_q | out_onehot;
        end
        if (is_position) begin
          have_position_q <= have_position_q | out_onehot;
        end
        if (load) begin
          issued_q           <= issued_q | sel_onehot;
          stage_valid_q      <= 1'b1;
        end else if (accept) begin
          stage_valid_q      <= 1'b0;
        end
      end
      in_flight_q <= in_flight_q + 3'(accept) - 3'(res_valid_o);
    end
  end

  always_ff @(posedge clk_i) begin
    if (is_force) begin
      force_q[out_axis] <= out_word_i;
    end
    if (is_position) begin
      position_q[out_axis] <= out_word_i;
    end
    if (load) begin
      stage_axis_q     <= sel_axis;
      stage_force_q    <= force_q[sel_axis];
      stage_position_q <= position_q[sel_axis];
    end
  end

  assign settled_o = !sel_valid && !stage_valid_q && !out_valid_i && (in_flight_q == 3'(res_valid_o));
  assign busy_o    = (in_flight_q != '0) || interp_busy;

endmodule
