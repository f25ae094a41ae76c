// interp_quadratic: the inverse force-field nonlinearity i_c(F, x) by piecewise 2nd-order
// surfaces (section VI-A, method 2; Table III): a (30 position x 30 force) grid of pieces, each
// with five coefficients fitted in gen (gen/actuator_tables.py), evaluated straight from
//   i = c0 + c1 u + c2 v + c3 u v + c4 v^2 = c0 + u (c1 + c3 v) + v (c2 + c4 v)   (Horner)
// with u (position) and v (force) the local coordinates in the piece, in [0, 1).
//
// Numbers (the golden model amb::golden::QuadraticModel does the same integer steps):
//   ports      position, force, current: 24-bit signed Q1.22 pu
//   axes       as interp_bilinear (interp_axis_clamp, offset x scale >> 10 = index . 16-bit u/v)
//   table      c0..c4: 18-bit signed Q2.16, one single-clock block RAM each, address ix * 32 + iy;
//              c3's is read at two addresses at once (two ports, or a copy)
//   buckets    f_bucket: iy0, the first piece of each bucket of 2^11 force offsets (offset >> 11);
//              gen refuses a force axis on which a bucket spans more than two pieces, so the
//              piece of an offset is iy0 or iy0 + 1 of its bucket
//   t1 = sat18((c1 2^16 + c3 v + 2^15) >> 16)    Q2.16, round half up
//   t2 = sat18((c2 2^16 + c4 v + 2^15) >> 16)
//   acc = c0 2^16 + 2^9 + u t1                    Q2.32 (+ the result's rounding half)
//   i_c = limit((acc + v t2) >> 10)               Q1.22, limited to +-1 pu (interp_limit)
// gen/interp_tables.py refuses coefficients for which t1 or t2 would leave Q2.16, so their
// saturation is a safety net that no accepted table reaches; the sum cannot overflow (36 bits).
//
// Schedule: ONE MULT18X18, shared, and three adders (t1 and t2, acc, the result). The
// multiplier's operands sit in fabric registers (ma_q, mb_q, loaded through an AND-OR of the
// one-hot step: Yosys maps a case mux on this family to a MUXF tree fed by LUT1s, twice the
// size) and its product in one (prod_q, loaded every clock); every coefficient is registered
// again in fabric after its block RAM, so no RAM output reaches the multiplier's operands in the
// clock of its read (a block RAM's clock-to-out is over half the clock). c3 is needed first, one
// clock after the force index is known: it is read a clock early, at both pieces its force bucket
// can hold, and the force product picks one. Edges after the accepting edge 0 (step_q[k] is high
// in the clock after edge k):
//   0 operands offset_x, scale_x                  1 product: x coordinate; operands offset_F, scale_F;
//                                                   iy0 of the force bucket
//   2 product: F coordinate; RAM read of c3 at (ix from prod_q, iy0) and (ix, iy0 + 1)
//   3 v; c3 of the piece the F coordinate names; RAM read of c0, c1, c2, c4 at (ix_q, iy from
//     prod_q): every address comes from registers, so no multiplier output reaches a block RAM in
//     the same clock
//   4 operands c3, v; c0, c1, c2, c4 in fabric registers
//   5 product c3 v; operands c4, v             6 product c4 v; t1 = sat(c1 + c3 v) -> operands t1, u
//   7 product u t1; t2 = sat(c2 + c4 v) -> operands t2, v
//   8 product v t2; acc = c0 + u t1            9 result = limit(acc + v t2)
// The result is registered 9 clocks after the accepting edge (10 clocks for one request). The
// multiplier takes operands at edges 0, 1, 4, 5, 6 and 7, so a new request is accepted 8 clocks
// after the previous one at the earliest (5 requests: 10 + 4 * 8 = 42 clocks; the paper's VHDL
// took 10 and 50). amb::golden::ControllerModel models this handshake (kQuadraticLatency = 9).
//
// Tables: $readmemh of TABLE_DIR/{geometry,c0,c1,c2,c3,c4,f_bucket}.memh (gen/interp_tables.py); in
// simulation +interp_quadratic_dir=DIR overrides TABLE_DIR.
module interp_quadratic #(
  parameter TABLE_DIR = "interp/quadratic",
  parameter int X_PIECES = 30,
  parameter int F_PIECES = 30,
  parameter int TAG_BITS = 3
) (
  input  logic                clk_i,
  input  logic                rst_ni,
  // requests
  input  logic                req_valid_i,
  output logic                req_ready_o,
  input  logic [23:0]         req_position_i,  // x / x0, Q1.22
  input  logic [23:0]         req_force_i,     // F / F_1pu, Q1.22
  input  logic [TAG_BITS-1:0] req_tag_i,
  // results, in request order, no back-pressure
  output logic                res_valid_o,
  output logic [23:0]         res_current_o,   // i_c / i_c,max, Q1.22
  output logic                res_clamped_o,   // position or force was outside the table
  output logic                res_saturated_o, // the current was limited to +-1 pu
  output logic [TAG_BITS-1:0] res_tag_o,
  // batch counters (interp_batch_stats)
  output logic                busy_o,
  output logic                batch_done_o,
  output logic [15:0]         batch_clocks_o,
  output logic [7:0]          batch_requests_o,
  output logic [7:0]          batch_clamps_o
);

  localparam int VarBits = amb_pkg::VariableBits;
  localparam int CoeffBits = 18;                  // Q2.16
  localparam int FracBits = 16;
  localparam int OffsetBits = 17;
  localparam int ScaleFrac = 10;
  localparam int ProductBits = 36;
  localparam int XBits = $clog2(X_PIECES);
  localparam int FBits = $clog2(F_PIECES);
  localparam int AddrBits = XBits + FBits;
  localparam int Depth = 1 << AddrBits;
  localparam int SumBits = 36;                    // |c0 2^16| + |u t1| + |v t2| < 2^35
  localparam int FBucketShift = 11;               // gen.interp_tables.F_BUCKET_SHIFT
  localparam int FBuckets = 1 << (OffsetBits - FBucketShift);

  // ---------------------------------------------------------------- tables
  logic [VarBits-1:0] geometry [8];
  logic [CoeffBits-1:0] c0_rom [Depth];
  logic [CoeffBits-1:0] c1_rom [Depth];
  logic [CoeffBits-1:0] c2_rom [Depth];
  logic [CoeffBits-1:0] c3_rom [Depth];
  logic [CoeffBits-1:0] c4_rom [Depth];
  logic [FBits-1:0] f_bucket_rom [FBuckets];

  initial begin : load_tables
`ifndef SYNTHESIS
    string dir;
    if (!$value$plusargs("interp_quadratic_dir=%s", dir)) begin
      dir = TABLE_DIR;
    end
    $readmemh({dir, "/geometry.memh"}, geometry);
    $readmemh({dir, "/c0.memh"}, c0_rom);
    $readmemh({dir, "/c1.memh"}, c1_rom);
    $readmemh({dir, "/c2.memh"}, c2_rom);
    $readmemh({dir, "/c3.memh"}, c3_rom);
    $readmemh({dir, "/c4.memh"}, c4_rom);
    $readmemh({dir, "/f_bucket.memh"}, f_bucket_rom);
`else
    $readmemh({TABLE_DIR, "/geometry.memh"}, geometry);
    $readmemh({TABLE_DIR, "/c0.memh"}, c0_rom);
    $readmemh({TABLE_DIR, "/c1.memh"}, c1_rom);
    $readmemh({TABLE_DIR, "/c2.memh"}, c2_rom);
    $readmemh({TABLE_DIR, "/c3.memh"}, c3_rom);
    $readmemh({TABLE_DIR, "/c4.memh"}, c4_rom);
    $readmemh({TABLE_DIR, "/f_bucket.memh"}, f_bucket_rom);
`endif
  end

  logic [VarBits-1:0] x_base, f_base;
  logic [OffsetBits-1:0] x_scale, x_limit, x_edge, f_scale, f_limit, f_edge;
  assign x_base = geometry[0];
  assign x_scale = geometry[1][OffsetBits-1:0];
  assign x_limit = geometry[2][OffsetBits-1:0];
  assign x_edge = geometry[3][OffsetBits-1:0];
  assign f_base = geometry[4];
  assign f_scale = geometry[5][OffsetBits-1:0];
  assign f_limit = geometry[6][OffsetBits-1:0];
  assign f_edge = geometry[7][OffsetBits-1:0];

  // ---------------------------------------------------------------- sequencer
  localparam int Steps = 9;
  localparam int Interval = 8;  // clocks between two accepts, at least
  logic [Steps-1:0] step_q;  // one-hot: the clock of the request in the schedule; 0 when idle
  logic accept, last;
  assign last = step_q[Steps-1];
  assign req_ready_o = (step_q[Interval-2:0] == '0);  // idle, or at the last two steps
  assign accept = req_valid_i && req_ready_o;

  // ---------------------------------------------------------------- offsets (at accept)
  logic [OffsetBits-1:0] x_offset, f_offset;
  logic x_clamped, f_clamped;

  interp_axis_clamp #(
    .VALUE_BITS(VarBits),
    .SHIFT(7),
    .OFFSET_BITS(OffsetBits)
  ) u_x_axis (
    .value_i(req_position_i),
    .base_i(x_base),
    .edge_i(x_edge),
    .limit_i(x_limit),
    .offset_o(x_offset),
    .clamped_o(x_clamped)
  );

  interp_axis_clamp #(
    .VALUE_BITS(VarBits),
    .SHIFT(7),
    .OFFSET_BITS(OffsetBits)
  ) u_f_axis (
    .value_i(req_force_i),
    .base_i(f_base),
    .edge_i(f_edge),
    .limit_i(f_limit),
    .offset_o(f_offset),
    .clamped_o(f_clamped)
  );

  logic [OffsetBits-1:0] f_offset_q;
  logic clamped_q, clamped_late_q;               // the late copies outlive the next accept
  logic [TAG_BITS-1:0] tag_q, tag_late_q;

  // ---------------------------------------------------------------- the multiplier
  logic [17:0] ma_d, mb_d;
  logic signed [17:0] ma_q, mb_q;
  logic signed [ProductBits-1:0] product, prod_q;
  assign product = ma_q * mb_q;

  // ---------------------------------------------------------------- the tables
  logic [FracBits-1:0] u_q, v_q;
  logic [XBits-1:0] ix_q;
  logic [FBits-1:0] iy0_q, iy0_next;
  logic [AddrBits-1:0] addr, c3_addr_a, c3_addr_b;
  assign addr = {ix_q, prod_q[ScaleFrac + FracBits +: FBits]};
  assign iy0_next = iy0_q + 1'b1;  // iy0 <= F_PIECES - 1: no wrap
  assign c3_addr_a = {prod_q[ScaleFrac + FracBits +: XBits], iy0_q};
  assign c3_addr_b = {prod_q[ScaleFrac + FracBits +: XBits], iy0_next};

  logic [CoeffBits-1:0] c0_ram, c1_ram, c2_ram, c3a_ram, c3b_ram, c4_ram;  // the RAMs' own registers
  logic signed [CoeffBits-1:0] c0_q, c1_q, c2_q, c3_q, c4_q;              // ... again in fabric
  always_ff @(posedge clk_i) begin
    if (step_q[1]) begin
      c3a_ram <= c3_rom[c3_addr_a];
      c3b_ram <= c3_rom[c3_addr_b];
    end
    if (step_q[2]) begin
      c0_ram <= c0_rom[addr];
      c1_ram <= c1_rom[addr];
      c2_ram <= c2_rom[addr];
      c4_ram <= c4_rom[addr];
    end
  end

  // ---------------------------------------------------------------- the adders
  // t = sat18((c 2^16 + 2^15 + product) >> 16) for c = c1 (step 5) and c2 (step 6): the constant
  // low half only adds the product's bit 15 as a carry into c + product[35:16] (20 bits, the
  // same bits as the 36-bit sum's top 20); acc = c0 2^16 + 2^9 + u t1 (step 7); the result
  // limit((acc + v t2) >> 10) (step 8). Each adder takes registers only.
  localparam int TBits = SumBits - 16;
  logic signed [CoeffBits-1:0] t_coef_q;  // c1, then c2
  logic signed [SumBits-1:0] acc_q;
  logic [TBits+1:0] t_wide;
  logic [TBits-1:0] t_sum;
  logic [SumBits-1:0] sum;
  logic [CoeffBits-1:0] sum_q16;  // sat18(t_sum)
  logic [VarBits-1:0] sum_q22;    // limit(sum >> 10)
  logic sum_limited;

  // ({a, 1} + {b, c}) >> 1 = a + b + c: the carry-in of one carry chain
  assign t_wide = {(TBits + 1)'(t_coef_q), 1'b1} + {1'b0, prod_q[SumBits-1:16], prod_q[15]};
  assign t_sum = t_wide[TBits:1];
  assign sum = acc_q + prod_q;

  interp_saturate #(.IN_BITS(TBits), .OUT_BITS(CoeffBits)) u_sat_t (
    .value_i(t_sum),
    .value_o(sum_q16)
  );
  interp_limit #(.IN_BITS(SumBits - 10), .OUT_BITS(VarBits), .LIMIT(1 << 22)) u_limit (
    .value_i(sum[SumBits-1:10]),
    .value_o(sum_q22),
    .limited_o(sum_limited)
  );

  // operands for the next clock's product (0 when no step multiplies)
  logic use_v;
  assign use_v = step_q[3] || step_q[4] || step_q[6];
  assign ma_d = ({18{accept}} & {1'b0, x_offset})
              | ({18{step_q[0]}} & {1'b0, f_offset_q})
              | ({18{step_q[3]}} & c3_q)
              | ({18{step_q[4]}} & c4_q)
              | ({18{step_q[5] || step_q[6]}} & sum_q16);
  assign mb_d = ({18{accept}} & {1'b0, x_scale})
              | ({18{step_q[0]}} & {1'b0, f_scale})
              | ({18{step_q[5]}} & {2'b0, u_q})
              | ({18{use_v}} & {2'b0, v_q});

  // ---------------------------------------------------------------- registers
  logic res_valid_q, res_clamped_q, res_saturated_q;
  logic [VarBits-1:0] res_current_q;
  logic [TAG_BITS-1:0] res_tag_q;

  always_ff @(posedge clk_i or negedge rst_ni) begin
    if (!rst_ni) begin
      step_q <= '0;
      res_valid_q <= 1'b0;
    end else begin
      step_q <= {step_q[Steps-2:0], accept};
      res_valid_q <= last;
    end
  end

  always_ff @(posedge clk_i) begin
    ma_q <= $signed(ma_d);
    mb_q <= $signed(mb_d);
    prod_q <= product;
    if (accept) begin
      f_offset_q <= f_offset;
      clamped_q <= x_clamped || f_clamped;
      tag_q <= req_tag_i;
    end
    if (step_q[0]) begin
      iy0_q <= f_bucket_rom[f_offset_q[OffsetBits-1:FBucketShift]];
    end
    if (step_q[1]) begin  // x coordinate: offset * scale >> 10 (< cells * 2^16 by the limit)
      u_q <= prod_q[ScaleFrac +: FracBits];
      ix_q <= prod_q[ScaleFrac + FracBits +: XBits];
    end
    if (step_q[2]) begin
      v_q <= prod_q[ScaleFrac +: FracBits];
      c3_q <= (prod_q[ScaleFrac + FracBits +: FBits] == iy0_q) ? c3a_ram : c3b_ram;
    end
    if (step_q[3]) begin
      clamped_late_q <= clamped_q;
      tag_late_q <= tag_q;
      c0_q <= c0_ram;
      c1_q <= c1_ram;
      c2_q <= c2_ram;
      c4_q <= c4_ram;
    end
    if (step_q[4]) begin
      t_coef_q <= c1_q;
    end
    if (step_q[5]) begin
      t_coef_q <= c2_q;
    end
    if (step_q[7]) begin
      acc_q <= SumBits'($signed({c0_q, 16'h0200})) + prod_q;
    end
    if (step_q[8]) begin
      res_current_q <= sum_q22;
      res_saturated_q <= sum_limited;
      res_clamped_q <= clamped_late_q;
      res_tag_q <= tag_late_q;
    end
  end

  assign res_valid_o = res_valid_q;
  assign res_current_o = res_current_q;
  assign res_clamped_o = res_clamped_q;
  assign res_saturated_o = res_saturated_q;
  assign res_tag_o = res_tag_q;

  interp_batch_stats #(
    .CLOCK_BITS(16),
    .COUNT_BITS(8),
    .PENDING_BITS(4)
  ) u_stats (
    .clk_i(clk_i),
    .rst_ni(rst_ni),
    .accept_i(accept),
    .result_i(last),
    .clamped_i(clamped_late_q),
    .busy_o(busy_o),
    .batch_done_o(batch_done_o),
    .batch_clocks_o(batch_clocks_o),
    .batch_requests_o(batch_requests_o),
    .batch_clamps_o(batch_clamps_o)
  );

  // Bits without information: the sum's bits below the 2^-22 of the result (rounded off); the
  // carry-in trick's spare ends of t_wide; the geometry words' spare high bits.
  logic unused_bits;
  assign unused_bits = ^{sum[9:0], t_wide[TBits+1], t_wide[0],
                         geometry[1][VarBits-1:OffsetBits], geometry[2][VarBits-1:OffsetBits],
                         geometry[3][VarBits-1:OffsetBits], geometry[5][VarBits-1:OffsetBits],
                         geometry[6][VarBits-1:OffsetBits], geometry[7][VarBits-1:OffsetBits]};

endmodule
