// mac_lane: one multiply-accumulate lane of mac_engine (see mac_engine.sv for the instruction word,
// the variable map and the timing). It owns its program RAM and its copy of the variable RAM
// (every lane reads all variables through its own port A; the engine writes all copies at once
// through port B), and a pipeline of nine stages, one instruction a clock, before the engine's
// write-back register (stage 10). Instruction n of a run started at edge E0 is held by stage k
// after edge E(n+k):
//
//   1  fetch       program RAM word at pc n                 (block-RAM registered read)
//   2  decode      instruction register; a stop is seen here (the two fetches behind it are dropped)
//   3  operand     variable RAM word at the source           (block-RAM registered read)
//   4  operand     the RAM word in a register beside the RAM (the block-RAM clock-to-out has a
//                  clock to itself, with no long route behind it)
//   5  operand     the multipliers' own operand registers (mult18_reg: the DSP's input registers)
//   6  multiply    four partial products, each 18 x 18 bits, in the DSPs' output registers
//   7  product     the exact 52-bit product: the middle terms summed into the concatenated outer
//                  two (two carry chains that overlap, no multiplier or RAM in front)
//   8  accumulate  acc = (first term of the row ? 2^21 : acc) + product
//   9  write-back  word = saturate24(acc >>> 22), registered (round half up: the 2^21 is already in)
//  10  write-back   the engine's register of the chosen lane's word (hdl/mac_engine.sv), which
//                  goes into every copy of the variable RAM at edge E(n+11)
//                  (write_back_delay in config/hardware.toml)
//
// The stages exist for the clock: every register-to-register path holds at most one block-RAM
// clock-to-out, one multiplier, or one (double) carry chain, so the lane closes 100 MHz on an ECP5
// speed 6 (docs/fpga_timing.md), also with four lanes on the chip, where the variable RAM and the
// multipliers end up far apart: the two operand stages split that distance. Stages 5 and 6 are
// the registers inside the four MULT18X18D (mult18_reg.sv), so the multiply itself never shares a
// clock with a route: the route from stage 4 ends at the DSP's inputs, the one to stage 7 starts
// at its outputs. Starting the accumulator of each row at 2^21 instead of 0 makes the final
// arithmetic shift a round-half-up of the exact sum, (sum + 2^21) >>> 22, exactly as
// amb::fx::round_shift, without an extra adder at write-back.
//
// Product split: operand a = a_hi 2^17 + a_lo, coefficient b = b_hi 2^17 + b_lo (a_lo, b_lo
// unsigned 17 bits; a_hi 7, b_hi 11 bits signed), so a b = a_hi b_hi 2^34 + (a_hi b_lo + a_lo b_hi)
// 2^17 + a_lo b_lo. a_lo b_lo < 2^34, so the outer terms are a concatenation, not a sum.
//
// Program banks (PROG_BANKS = 2): the program RAM holds two banks of PROG_DEPTH words, physical
// address {bank, pc}. Fetch reads the active bank prog_bank_i, the host port (port B) the other
// one, the shadow bank; the engine exchanges them between runs. PROG_BANKS = 1: one bank, which
// the fetch and the host port share (prog_bank_i unused). PROG_INIT_FILE loads bank 0.
module mac_lane #(
  parameter int PROG_DEPTH = amb_pkg::PlantProgramDepth,
  parameter int PROG_BANKS = 1,
  parameter int INDEX_BITS = amb_pkg::IndexBits,
  parameter PROG_INIT_FILE = "",
  localparam int CoefBits = amb_pkg::CoefficientBits,  // model coefficients, Table IV
  localparam int VarBits = amb_pkg::VariableBits,     // variables, Table IV
  localparam int FracBits = amb_pkg::FractionBits,    // fraction of both, Table IV
  localparam int AddrBits = INDEX_BITS + 1,
  localparam int InstrBits = CoefBits + 2 * AddrBits + 2,
  localparam int PcBits = $clog2(PROG_DEPTH),
  localparam int VarDepth = 4 << INDEX_BITS,
  localparam int VarAddrBits = INDEX_BITS + 2
) (
  input  logic                   clk_i,
  input  logic                   rst_ni,
  // control from the engine
  input  logic                   start_i,         // begin at pc 0 (the engine starts only when idle)
  input  logic                   bank_i,          // state bank holding x[k]
  input  logic                   prog_bank_i,     // active program bank (PROG_BANKS = 2)
  output logic                   active_o,        // fetching, or an instruction in the pipeline
  output logic                   active_next_o,   // active_o after the coming clock edge
  // write-back request (stage 9); the engine writes it at the coming clock edge
  output logic                   wb_valid_o,
  output logic [AddrBits-1:0]    wb_dest_o,       // logical destination address
  output logic [VarBits-1:0]     wb_word_o,
  output logic                   wb_saturated_o,
  // port B of this lane's copy of the variable RAM (driven by the engine, same for all lanes)
  input  logic                   var_en_i,
  input  logic                   var_we_i,
  input  logic [VarAddrBits-1:0] var_addr_i,      // physical address
  input  logic [VarBits-1:0]     var_wdata_i,
  output logic [VarBits-1:0]     var_rdata_o,
  // port B of the program RAM (host)
  input  logic                   prog_en_i,
  input  logic                   prog_we_i,
  input  logic [PcBits-1:0]      prog_addr_i,
  input  logic [InstrBits-1:0]   prog_wdata_i,
  output logic [InstrBits-1:0]   prog_rdata_o
);

  localparam int ProductBits = CoefBits + VarBits;          // 52: exact signed product
  localparam int AccBits = ProductBits + PcBits;            // a row cannot outgrow it (see engine)
  localparam int ResultLsb = FracBits;                      // bit of acc that becomes result bit 0
  localparam int ResultMsb = FracBits + VarBits - 1;        // bit of acc that becomes the sign
  localparam logic [AccBits-1:0] Half = AccBits'(1) << (FracBits - 1);   // 2^21
  localparam logic [PcBits-1:0] LastPc = PcBits'(PROG_DEPTH - 1);

  // ---- stage 1: fetch ------------------------------------------------------------------------
  logic              fetch_q, fetch_d;
  logic [PcBits-1:0] pc_q, pc_d;
  logic [InstrBits-1:0] instr;

  if (PROG_BANKS == 2) begin : g_two_banks
    dp_bram #(
      .WIDTH      (InstrBits),
      .DEPTH      (2 * PROG_DEPTH),
      .INIT_FILE  (PROG_INIT_FILE),
      .INIT_WORDS (PROG_DEPTH)
    ) u_program (
      .clk_i      (clk_i),
      .a_en_i     (fetch_q),
      .a_addr_i   ({prog_bank_i, pc_q}),
      .a_rdata_o  (instr),
      .b_en_i     (prog_en_i),
      .b_we_i     (prog_we_i),
      .b_addr_i   ({~prog_bank_i, prog_addr_i}),
      .b_wdata_i  (prog_wdata_i),
      .b_rdata_o  (prog_rdata_o)
    );
  end else begin : g_one_bank
    logic unused_prog_bank;
    assign unused_prog_bank = prog_bank_i;
    dp_bram #(
      .WIDTH      (InstrBits),
      .DEPTH      (PROG_DEPTH),
      .INIT_FILE  (PROG_INIT_FILE)
    ) u_program (
      .clk_i      (clk_i),
      .a_en_i     (fetch_q),
      .a_addr_i   (pc_q),
      .a_rdata_o  (instr),
      .b_en_i     (prog_en_i),
      .b_we_i     (prog_we_i),
      .b_addr_i   (prog_addr_i),
      .b_wdata_i  (prog_wdata_i),
      .b_rdata_o  (prog_rdata_o)
    );
  end

  // ---- stage 2: decode ----------------------------------------------------------------------
  logic                   valid1_q, valid1_d;
  logic                   valid2_q, valid2_d;
  logic [InstrBits-1:0]   instr2_q;
  logic                   stop_seen;
  logic [CoefBits-1:0]    instr_coef;
  logic [AddrBits-1:0]    instr_source, instr_dest;
  logic                   instr_row_end, instr_stop;
  logic [VarAddrBits-1:0] source_addr;

  assign instr_coef    = instr2_q[CoefBits-1:0];
  assign instr_source  = instr2_q[CoefBits +: AddrBits];
  assign instr_dest    = instr2_q[CoefBits + AddrBits +: AddrBits];
  assign instr_row_end = instr2_q[InstrBits-2];
  assign instr_stop    = instr2_q[InstrBits-1];

  // A stop in stage 2 ends the fetch; the words fetched behind it (stage 1 and the one in the
  // RAM) are dropped.
  assign stop_seen = valid2_q & instr_stop;
  assign fetch_d   = start_i | (fetch_q & ~stop_seen & (pc_q != LastPc));
  assign pc_d      = start_i ? '0 : (fetch_q ? pc_q + 1'b1 : pc_q);
  assign valid1_d  = fetch_q & ~stop_seen;
  assign valid2_d  = valid1_q & ~stop_seen;

  // ---- stage 3: operand read: x[k] from the current bank, inputs and outputs from the io region
  assign source_addr = instr_source[AddrBits-1]
                     ? {2'b10, instr_source[INDEX_BITS-1:0]}
                     : {1'b0, bank_i, instr_source[INDEX_BITS-1:0]};

  logic [VarBits-1:0] operand3;
  logic               valid3_q, row_end3_q;
  logic [AddrBits-1:0] dest3_q;
  logic [CoefBits-1:0] coef3_q;

  dp_bram #(
    .WIDTH     (VarBits),
    .DEPTH     (VarDepth),
    .INIT_FILE ("")
  ) u_variables (
    .clk_i     (clk_i),
    .a_en_i    (valid2_q),
    .a_addr_i  (source_addr),
    .a_rdata_o (operand3),
    .b_en_i    (var_en_i),
    .b_we_i    (var_we_i),
    .b_addr_i  (var_addr_i),
    .b_wdata_i (var_wdata_i),
    .b_rdata_o (var_rdata_o)
  );

  // ---- stage 4: the RAM word registered beside the RAM ------------------------------------------
  logic                valid4_q, row_end4_q;
  logic [AddrBits-1:0] dest4_q;
  logic [VarBits-1:0]  operand4_q;
  logic [CoefBits-1:0] coef4_q;

  // ---- stages 5 and 6: the four partial products, each one MULT18X18D with its own registers:
  // the operand halves of stage 4 load the DSPs' input registers when valid4_q (stage 5), their
  // products the output registers when valid5_q (stage 6).
  localparam int LoBits = 17;    // low halves a_lo, b_lo: unsigned
  localparam int MidBits = 29;   // |a_lo b_hi| + |a_hi b_lo| < 2^27 + 2^23: 29 bits signed

  logic                valid5_q, row_end5_q;
  logic [AddrBits-1:0] dest5_q;
  logic signed [17:0]  a_lo, a_hi, b_lo, b_hi;
  logic                valid6_q, row_end6_q;
  logic [AddrBits-1:0] dest6_q;
  logic signed [35:0]  pp_ll_q, pp_lh_q, pp_hl_q, pp_hh_q;

  assign a_lo = $signed({1'b0, operand4_q[LoBits-1:0]});
  assign a_hi = 18'($signed(operand4_q[VarBits-1:LoBits]));
  assign b_lo = $signed({1'b0, coef4_q[LoBits-1:0]});
  assign b_hi = 18'($signed(coef4_q[CoefBits-1:LoBits]));

  mult18_reg u_pp_ll (.clk_i, .operand_en_i(valid4_q), .product_en_i(valid5_q),
                      .a_i(a_lo), .b_i(b_lo), .p_o(pp_ll_q));
  mult18_reg u_pp_lh (.clk_i, .operand_en_i(valid4_q), .product_en_i(valid5_q),
                      .a_i(a_lo), .b_i(b_hi), .p_o(pp_lh_q));
  mult18_reg u_pp_hl (.clk_i, .operand_en_i(valid4_q), .product_en_i(valid5_q),
                      .a_i(a_hi), .b_i(b_lo), .p_o(pp_hl_q));
  mult18_reg u_pp_hh (.clk_i, .operand_en_i(valid4_q), .product_en_i(valid5_q),
                      .a_i(a_hi), .b_i(b_hi), .p_o(pp_hh_q));

  // ---- stage 7: product = outer concatenation + (middle sum << 17) ------------------------------
  logic                          valid7_q, row_end7_q;
  logic [AddrBits-1:0]           dest7_q;
  logic signed [MidBits-1:0]     mid;
  logic signed [ProductBits-1:0] outer;
  logic signed [ProductBits-1:0] product7_q;

  assign mid   = MidBits'(pp_lh_q) + MidBits'(pp_hl_q);
  assign outer = {pp_hh_q[ProductBits-2*LoBits-1:0], pp_ll_q[2*LoBits-1:0]};

  // ---- stage 8: accumulate -------------------------------------------------------------------
  logic                valid8_q, row_open_q, row_open_d;
  logic [AddrBits-1:0] dest8_q;
  logic [AccBits-1:0]  acc_q, acc_d;

  assign acc_d = (row_open_q ? acc_q : Half) + AccBits'(product7_q);
  assign row_open_d = start_i ? 1'b0 : (valid7_q ? ~row_end7_q : row_open_q);

  // ---- stage 9: round (already in) and saturate, registered ------------------------------------
  logic                valid9_q, saturated9_q;
  logic [AddrBits-1:0] dest9_q;
  logic [VarBits-1:0]  word9_q;
  logic                fits;
  logic [VarBits-1:0]  word_d;

  // The result fits 24 bits when acc bits [AccBits-1:ResultMsb] are all equal.
  assign fits   = (acc_q[AccBits-1:ResultMsb] == '0) || (acc_q[AccBits-1:ResultMsb] == '1);
  assign word_d = fits ? acc_q[ResultMsb:ResultLsb]
                       : {acc_q[AccBits-1], {(VarBits-1){~acc_q[AccBits-1]}}};

  assign wb_valid_o     = valid9_q;
  assign wb_dest_o      = dest9_q;
  assign wb_saturated_o = valid9_q & saturated9_q;
  assign wb_word_o      = word9_q;

  assign active_o      = fetch_q | valid1_q | valid2_q | valid3_q | valid4_q | valid5_q | valid6_q
                       | valid7_q | valid8_q | valid9_q;
  assign active_next_o = fetch_d | valid1_d | valid2_d | valid2_q | valid3_q | valid4_q | valid5_q
                       | valid6_q | (valid7_q & row_end7_q) | valid8_q;

  // ---- registers ---------------------------------------------------------------------------
  always_ff @(posedge clk_i or negedge rst_ni) begin
    if (!rst_ni) begin
      fetch_q    <= 1'b0;
      pc_q       <= '0;
      valid1_q   <= 1'b0;
      valid2_q   <= 1'b0;
      valid3_q   <= 1'b0;
      valid4_q   <= 1'b0;
      valid5_q   <= 1'b0;
      valid6_q   <= 1'b0;
      valid7_q   <= 1'b0;
      valid8_q   <= 1'b0;
      valid9_q   <= 1'b0;
      row_open_q <= 1'b0;
    end else begin
      fetch_q    <= fetch_d;
      pc_q       <= pc_d;
      valid1_q   <= valid1_d;
      valid2_q   <= valid2_d;
      valid3_q   <= valid2_q;
      valid4_q   <= valid3_q;
      valid5_q   <= valid4_q;
      valid6_q   <= valid5_q;
      valid7_q   <= valid6_q;
      valid8_q   <= valid7_q & row_end7_q;
      valid9_q   <= valid8_q;
      row_open_q <= row_open_d;
    end
  end

  // Data path: no reset (qualified by the valid bits), and each stage loads only when it holds an
  // instruction, so idle clocks cost neither toggles nor simulation time (all but instr2_q and
  // operand4_q, whose RAMs hold their outputs when idle).
  always_ff @(posedge clk_i) begin
    // The program RAM's word is taken every clock, like operand4_q below and for the same reason:
    // a clock enable on valid1_q gathers all 46 flip-flops around that one net, far from the RAMs
    // the word comes from (two banks of 4096 words, the 1-lane controller's, span two dozen block RAMs). Only a
    // word fetched in the clock before is used (valid2_q); the RAM holds its output otherwise.
    instr2_q <= instr;
    if (valid2_q) begin
      coef3_q    <= instr_coef;
      dest3_q    <= instr_dest;
      row_end3_q <= instr_row_end;
    end
    // The RAM word is taken every clock (no enable): a clock-enable would tie this register to the
    // lane's valid3_q net and pull it away from the RAM; the next stage loads it only when valid.
    operand4_q <= operand3;
    if (valid3_q) begin
      coef4_q    <= coef3_q;
      dest4_q    <= dest3_q;
      row_end4_q <= row_end3_q;
    end
    if (valid4_q) begin
      dest5_q    <= dest4_q;
      row_end5_q <= row_end4_q;
    end
    if (valid5_q) begin
      dest6_q    <= dest5_q;
      row_end6_q <= row_end5_q;
    end
    if (valid6_q) begin
      product7_q <= outer + (ProductBits'(mid) <<< LoBits);
      dest7_q    <= dest6_q;
      row_end7_q <= row_end6_q;
    end
    if (valid7_q) begin
      acc_q      <= acc_d;
      dest8_q    <= dest7_q;
    end
    if (valid8_q) begin
      word9_q      <= word_d;
      saturated9_q <= ~fits;
      dest9_q      <= dest8_q;
    end
  end

  // Bits that carry no information: the partial products' top bits repeat their sign.
  logic unused_pp;
  assign unused_pp = ^{pp_ll_q[35:2*LoBits], pp_lh_q[35:MidBits], pp_hl_q[35:MidBits],
                       pp_hh_q[35:ProductBits-2*LoBits]};

endmodule
